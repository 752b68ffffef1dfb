#include "granular_isph/shifting.hpp"

#include <algorithm>
#include <cmath>

namespace granular_isph {

namespace {
// A shift must not carry a particle closer than dx/2 to a wall face (the contact distance of
// enforceWallContact): the tangential shift of a surface particle at the tip of a front on a bed
// points forward-down, into the floor.
void keepOffWalls(const IsphContext &ctx, std::size_t i, double *dr) {
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *normal = s.real(ctx.f->wall_normal), *depth = s.real(ctx.f->wall_depth);
  const double contact = 0.5 * ctx.config->dx;
  for (auto e = p.begin(i); e < p.end(i); ++e) {
    const int j = p.j[e];
    if (ctx.isFluid(j) || depth[j] <= 0.0) continue;
    double xij[3];
    ctx.pair(i, j, xij);
    const double *n = &normal[3 * static_cast<std::size_t>(j)];
    const double facing = n[0] * xij[0] + n[1] * xij[1] + n[2] * xij[2];
    if (facing <= 0.0) continue; // this wall particle's face looks away (boundary.hpp facesWall)
    const double d = facing - depth[j];
    const double dn = n[0] * dr[0] + n[1] * dr[1] + n[2] * dr[2];
    const double allowed = std::min(0.0, contact - d); // the largest move towards this face
    if (dn < allowed)
      for (int a = 0; a < 3; ++a) dr[a] += (allowed - dn) * n[a];
  }
}
} // namespace

ShiftPairs::ShiftPairs(const IsphContext &ctx)
    : W_(ctx.pairs->w.data()), F_(ctx.pairs->f.data()), surface_(ctx.store->real(ctx.f->free_surface)),
      kind_(ctx.store->integer(ctx.f->kind)), w_dx_(ctx.kernel->value(ctx.config->dx)), V_(ctx.volume) {}

void shiftParticles(const IsphContext &ctx, double dt, const std::vector<ShiftSums> &sums,
                    std::vector<double> *shift) {
  const Config &c = *ctx.config;
  ParticleStore &s = *ctx.store;
  const double *v = s.real(ctx.f->velocity), *surface = s.real(ctx.f->free_surface);
  const double h = c.h(), cap = c.shifting_max * c.dx;
  shift->assign(3 * s.numOwned(), 0.0);
  const double *surface_normal = s.real(ctx.f->surface_normal);
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    // surface particles shift along their surface; particles within a support of the surface along
    // the surface of their nearest surface neighbour (Lind et al. 2012, section 3.3)
    const ShiftSums &sum = sums[k];
    const double *n = surface[i] > 0.5   ? &surface_normal[3 * i]
                      : sum.nearest >= 0 ? &surface_normal[3 * static_cast<std::size_t>(sum.nearest)]
                                         : nullptr;
    double gc[3] = {sum.grad_c[0], sum.grad_c[1], sum.grad_c[2]};
    if (n) {
      const double gn = gc[0] * n[0] + gc[1] * n[1] + gc[2] * n[2];
      for (int a = 0; a < 3; ++a) gc[a] -= gn * n[a];
    }
    const double speed =
        std::sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]);
    const double D = c.shifting_coefficient * h * speed * dt;
    double dr[3], norm2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      dr[a] = a < c.dim ? -D * gc[a] : 0.0;
      norm2 += dr[a] * dr[a];
    }
    const double scale = norm2 > cap * cap ? cap / std::sqrt(norm2) : 1.0;
    for (int a = 0; a < 3; ++a) dr[a] *= scale;
    if (ctx.mayTouchWall(k)) keepOffWalls(ctx, i, dr);
    for (int a = 0; a < 3; ++a) (*shift)[3 * i + a] = dr[a];
  }
}

} // namespace granular_isph
