#include "granular_isph/shear_rate.hpp"

#include "granular_isph/boundary.hpp"
#include "granular_isph/operators.hpp"

#include <cmath>
#include <cstring>

namespace granular_isph {

void shearRates(const IsphContext &ctx, const double *v, std::vector<double> *shear_rate) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *x = s.real(ctx.f->position);
  const double *normal = s.real(ctx.f->wall_normal), *depth = s.real(ctx.f->wall_depth);
  const bool no_slip = c.wall_slip == WallSlip::NoSlip;
  shear_rate->assign(ctx.fluid.size(), 0.0);
  // a radius inside the support: the pairs closer than it, with their own correction matrix; else
  // every pair, with the step's correction matrices
  const double radius = c.rheo.shear_rate_radius * c.dx, radius2 = radius * radius;
  const bool own_stencil = radius < c.support();
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    double G[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, moment[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      double xij[3];
      if (ctx.pair(i, j, xij) >= radius2 && own_stencil) continue;
      // moment_ab = sum V (grad W)_a (x_j - x_i)_b, as correctionMatrices
      if (own_stencil)
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) moment[3 * a + b] -= ctx.volume * p.f[e] * xij[a] * xij[b];
      double dv[3];
      if (ctx.isFluid(j)) {
        for (int a = 0; a < 3; ++a) dv[a] = v[3 * j + a] - v[3 * i + a];
      } else if (no_slip) {
        const double beta =
            noSlipFactor(&x[3 * i], &x[3 * j], &normal[3 * j], depth[j], c.wall_beta_max, c.dx);
        // the wall velocity the viscous operator gives: mirrored in the tangential part only
        double rel[3];
        for (int a = 0; a < 3; ++a) rel[a] = v[3 * j + a] - v[3 * i + a];
        tangentialPart(&normal[3 * j], rel, dv);
        for (int a = 0; a < 3; ++a) dv[a] *= beta;
      } else {
        for (int a = 0; a < 3; ++a) dv[a] = 0.0;
      }
      // G_ab before the correction: sum V dv_a (grad W)_b
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) G[a][b] += ctx.volume * dv[a] * p.f[e] * xij[b];
    }
    double own[9];
    if (own_stencil) correctionInverse(c.dim, moment, c.correction_min_conditioning, own);
    const double *L = own_stencil ? own : &ctx.L[9 * i];
    // corrected: G L^T, since grad f = L sum V df grad W
    double Gc[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        for (int m = 0; m < 3; ++m) Gc[a][b] += G[a][m] * L[3 * b + m];
    std::memcpy(G, Gc, sizeof G);
    double dd = 0.0;
    for (int a = 0; a < c.dim; ++a)
      for (int b = 0; b < c.dim; ++b) {
        const double d = 0.5 * (G[a][b] + G[b][a]);
        dd += d * d;
      }
    (*shear_rate)[k] = std::sqrt(2.0 * dd);
  }
}

} // namespace granular_isph
