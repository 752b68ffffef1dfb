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

// The velocity difference of a pair enters as v_j - v_i (fluid) or beta (v_wall - v_i) (no-slip wall);
// 0: the pair is left out (free slip).
double differenceFactor(const IsphContext &ctx, std::size_t i, int j) {
  if (ctx.isFluid(j)) return 1.0;
  const Config &c = *ctx.config;
  if (c.wall_slip != WallSlip::NoSlip) return 0.0;
  const ParticleStore &s = *ctx.store;
  const double *x = s.real(ctx.f->position);
  return noSlipFactor(&x[3 * i], &x[3 * j], &s.real(ctx.f->wall_normal)[3 * j], s.real(ctx.f->wall_depth)[j],
                      c.wall_beta_max, c.dx);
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
      diag_laplacian += beta * n.laplacian;
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) diag_t[b][a] += beta * n.t[b][a];
      if (ctx.isFluid(j)) {
        n.column = static_cast<PetscInt>(dim * row[j]);
        fluid.push_back(n);
      } else {
        for (int b = 0; b < dim; ++b) {
          wall_rhs[b] += beta * n.laplacian * v[3 * j + b];
          for (int a = 0; a < dim; ++a) wall_rhs[b] += beta * n.t[b][a] * v[3 * j + a];
        }
      }
    }
    const PetscInt own = static_cast<PetscInt>(dim * row[i]);
    for (int b = 0; b < dim; ++b) {
      for (const Neighbour &n : fluid) {
        for (int a = 0; a < dim; ++a)
          rows->add(n.column + a, -V * ((a == b ? n.laplacian : 0.0) + n.t[b][a]));
      }
      for (int a = 0; a < dim; ++a) rows->add(own + a, V * ((a == b ? diag_laplacian : 0.0) + diag_t[b][a]));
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
    double xij[3], t[3][3];
    ctx.pair(i, j, xij);
    pairTransposeBlock(ctx, i, e, xij, &grad_nu[3 * k], t);
    // fluid: beta 1 and v_j - v_i; wall: beta (v_wall - v_i)
    for (int b = 0; b < 3; ++b)
      for (int a = 0; a < 3; ++a) acc[b] += ctx.volume * beta * t[b][a] * (v[3 * j + a] - v[3 * i + a]);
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
      double xij[3], t[3][3];
      ctx.pair(i, j, xij);
      pairTransposeBlock(ctx, i, e, xij, &grad_nu[3 * k], t);
      // the reaction of the term m_i V beta t (v_wall - v*_i) of particle i's momentum balance
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a)
          force[3 * j + b] += mass[i] * ctx.volume * beta * t[b][a] * (vs[3 * i + a] - vs[3 * j + a]);
    }
  }
}

} // namespace granular_isph
