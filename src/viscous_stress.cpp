#include "granular_isph/viscous_stress.hpp"

#include "granular_isph/boundary.hpp"
#include "granular_isph/operators.hpp"

namespace granular_isph {

namespace {
// t[b][a]: the coefficient of (v_j - v_i)_a in component b of V^-1 T_i for pair entry e of particle i
// (x_ij = x_i - x_j), from (grad v)_ab = sum_j V (v_j - v_i)_b g_a and div v = sum_j V (v_j - v_i) . g,
// g = L_i grad W_ij.
void pairTransposeBlock(const IsphContext &ctx, std::size_t i, std::int64_t e, const double *xij,
                        const double *grad_nu, double t[3][3]) {
  const int dim = ctx.config->dim;
  const double two_over_d = 2.0 / dim;
  double g[3];
  correctedKernelGradient(&ctx.L[9 * i], ctx.pairs->f[e], xij, g);
  for (int b = 0; b < 3; ++b)
    for (int a = 0; a < 3; ++a)
      t[b][a] = b < dim && a < dim ? g[b] * grad_nu[a] - two_over_d * g[a] * grad_nu[b] : 0.0;
}

// The velocity difference of a pair enters as v_j - v_i (fluid) or beta (I - n n)(v_wall - v_i) (no-slip
// wall, tangential part only: boundary.hpp tangentialPart); 0: the pair is left out (free slip).
double differenceFactor(const IsphContext &ctx, std::size_t i, int j) {
  if (ctx.isFluid(j)) return 1.0;
  const Config &c = *ctx.config;
  if (c.wall_slip != WallSlip::NoSlip) return 0.0;
  const ParticleStore &s = *ctx.store;
  const double *x = s.real(ctx.f->position);
  return noSlipFactor(&x[3 * i], &x[3 * j], &s.real(ctx.f->wall_normal)[3 * j], s.real(ctx.f->wall_depth)[j],
                      c.wall_beta_max, c.dx);
}
// P = I for a fluid pair, I - n n for a wall pair: what the pair's velocity difference is multiplied by.
void differenceProjector(const IsphContext &ctx, int j, double P[3][3]) {
  const double *n = &ctx.store->real(ctx.f->wall_normal)[3 * j];
  const bool wall = !ctx.isFluid(j);
  for (int b = 0; b < 3; ++b)
    for (int a = 0; a < 3; ++a) P[b][a] = (a == b ? 1.0 : 0.0) - (wall ? n[b] * n[a] : 0.0);
}
} // namespace

void viscosityGradients(const IsphContext &ctx, std::vector<double> *grad_nu) {
  const NeighborList &p = *ctx.pairs;
  const double *nu = ctx.viscosity;
  grad_nu->assign(3 * ctx.fluid.size(), 0.0);
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    double *gn = &(*grad_nu)[3 * k];
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      if (!ctx.isFluid(j)) continue;
      double xij[3], g[3];
      ctx.pair(i, j, xij);
      correctedKernelGradient(&ctx.L[9 * i], p.f[e], xij, g);
      for (int a = 0; a < 3; ++a) gn[a] += ctx.volume * (nu[j] - nu[i]) * g[a];
    }
  }
}

void assembleCoupledViscousRows(const IsphContext &ctx, double dt, const std::vector<double> &grad_nu,
                                RowBuffer *rows, std::vector<double> *rhs) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *v = s.real(ctx.f->velocity);
  const std::int64_t *row = s.integer(ctx.f->fluid_row);
  const int dim = c.dim;
  const double V = ctx.volume;
  rows->clear();
  rows->reserve(dim * ctx.fluid.size(), dim * dim * p.j.size());
  const PetscInt first = ctx.fluid.empty() ? 0 : static_cast<PetscInt>(dim * row[ctx.fluid[0]]);
  rows->setColumnRange(first, first + static_cast<PetscInt>(dim * ctx.fluid.size()));
  rhs->assign(dim * ctx.fluid.size(), 0.0);
  struct Neighbour {
    PetscInt column; // first interlaced column of the fluid neighbour
    double laplacian, t[3][3];
  };
  std::vector<Neighbour> fluid;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    double diag_laplacian = 1.0, diag_t[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, wall_rhs[3] = {0, 0, 0};
    double diag_wall[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}; // the wall pairs' tangential Laplacian
    fluid.clear();
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      const double beta = differenceFactor(ctx, i, j);
      if (beta == 0.0) continue;
      double xij[3];
      Neighbour n;
      n.laplacian = dt * ctx.pairNu(i, j) * ctx.laplacianWeight(e, ctx.pair(i, j, xij));
      pairTransposeBlock(ctx, i, e, xij, &grad_nu[3 * k], n.t);
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) n.t[b][a] *= dt * V;
      if (ctx.isFluid(j)) {
        diag_laplacian += n.laplacian;
        for (int b = 0; b < 3; ++b)
          for (int a = 0; a < 3; ++a) diag_t[b][a] += n.t[b][a];
        n.column = static_cast<PetscInt>(dim * row[j]);
        fluid.push_back(n);
      } else {
        // beta (I - n n)(v_wall - v_i) through both the Laplacian and the transpose term
        double P[3][3], tP[3][3];
        differenceProjector(ctx, j, P);
        for (int b = 0; b < 3; ++b)
          for (int a = 0; a < 3; ++a) {
            tP[b][a] = 0.0;
            for (int m = 0; m < 3; ++m) tP[b][a] += n.t[b][m] * P[m][a];
            diag_wall[b][a] += beta * (n.laplacian * P[b][a] + tP[b][a]);
          }
        for (int b = 0; b < dim; ++b)
          for (int a = 0; a < dim; ++a)
            wall_rhs[b] += beta * (n.laplacian * P[b][a] + tP[b][a]) * v[3 * j + a];
      }
    }
    const PetscInt own = static_cast<PetscInt>(dim * row[i]);
    for (int b = 0; b < dim; ++b) {
      for (const Neighbour &n : fluid) {
        for (int a = 0; a < dim; ++a)
          rows->add(n.column + a, -V * ((a == b ? n.laplacian : 0.0) + n.t[b][a]));
      }
      for (int a = 0; a < dim; ++a)
        rows->add(own + a, V * ((a == b ? diag_laplacian : 0.0) + diag_t[b][a] + diag_wall[b][a]));
      rows->endRow();
      const double *grad_p = &ctx.old_pressure_gradient[3 * k];
      (*rhs)[dim * k + b] = V * (v[3 * i + b] + dt * (c.gravity[b] - grad_p[b] / c.rho) + wall_rhs[b]);
    }
  }
}

void addTransposeStress(const IsphContext &ctx, const double *v, std::size_t k,
                        const std::vector<double> &grad_nu, double *acc) {
  const NeighborList &p = *ctx.pairs;
  const std::size_t i = ctx.fluid[k];
  for (auto e = p.begin(i); e < p.end(i); ++e) {
    const int j = p.j[e];
    const double beta = differenceFactor(ctx, i, j);
    if (beta == 0.0) continue;
    double xij[3], t[3][3], P[3][3], dv[3];
    ctx.pair(i, j, xij);
    pairTransposeBlock(ctx, i, e, xij, &grad_nu[3 * k], t);
    differenceProjector(ctx, j, P);
    // fluid: beta 1 and v_j - v_i; wall: beta (I - n n)(v_wall - v_i)
    for (int m = 0; m < 3; ++m)
      dv[m] = P[m][0] * (v[3 * j] - v[3 * i]) + P[m][1] * (v[3 * j + 1] - v[3 * i + 1]) +
              P[m][2] * (v[3 * j + 2] - v[3 * i + 2]);
    for (int b = 0; b < 3; ++b)
      for (int a = 0; a < 3; ++a) acc[b] += ctx.volume * beta * t[b][a] * dv[a];
  }
}

void transposeStressWallForces(const IsphContext &ctx, const std::vector<double> &grad_nu, double *force) {
  if (ctx.config->wall_slip != WallSlip::NoSlip) return;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *vs = s.real(ctx.f->velocity_star), *mass = s.real(ctx.f->mass);
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      if (ctx.isFluid(j)) continue;
      const double beta = differenceFactor(ctx, i, j);
      double xij[3], t[3][3], rel[3], rel_t[3];
      ctx.pair(i, j, xij);
      pairTransposeBlock(ctx, i, e, xij, &grad_nu[3 * k], t);
      for (int a = 0; a < 3; ++a) rel[a] = vs[3 * i + a] - vs[3 * j + a];
      tangentialPart(&s.real(ctx.f->wall_normal)[3 * j], rel, rel_t);
      // the reaction of the term m_i V beta t (I - n n)(v_wall - v*_i) of particle i's momentum balance
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) force[3 * j + b] += mass[i] * ctx.volume * beta * t[b][a] * rel_t[a];
    }
  }
}

} // namespace granular_isph
