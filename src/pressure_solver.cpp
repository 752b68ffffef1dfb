#include "granular_isph/pressure_solver.hpp"

#include <algorithm>

namespace granular_isph {

PressureSolver::~PressureSolver() {
  if (A_) MatDestroy(&A_);
}

PetscErrorCode PressureSolver::setUp(MPI_Comm comm) {
  PetscFunctionBeginUser;
  comm_ = comm;
  PetscCall(solver_.setUp(comm, "ppe_", KSPCG, 1e-10));
  PetscFunctionReturn(0);
}

namespace {
double dot3(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// (L_i grad_i W_ij) for the pair k of particle i.
void correctedGradient(const IsphContext &ctx, std::size_t i, std::int64_t k, const double *xij, double *g) {
  const double F = ctx.pairs->f[k];
  const double *L = ctx.L + 9 * i;
  for (int a = 0; a < 3; ++a) g[a] = F * (L[3 * a] * xij[0] + L[3 * a + 1] * xij[1] + L[3 * a + 2] * xij[2]);
}
} // namespace

void assemblePressureRows(const IsphContext &ctx, double dt, RowBuffer *rows, std::vector<double> *rhs) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *vs = s.real(ctx.f->velocity_star), *rho = s.real(ctx.f->density);
  const double *surface = s.real(ctx.f->free_surface);
  const std::int64_t *row = s.integer(ctx.f->fluid_row);
  const double V = ctx.volume, rho0 = c.rho, alpha = c.ppe_density_relaxation;
  rows->clear();
  rhs->assign(ctx.fluid.size(), 0.0);
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    double diag = 0.0, div = 0.0, wall_term = 0.0;
    const bool dirichlet = surface[i] > 0.5;
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      double xij[3], g[3], dv[3];
      const double r2 = ctx.pair(i, j, xij);
      const double cij = ctx.laplacianWeight(e, r2);
      correctedGradient(ctx, i, e, xij, g);
      for (int a = 0; a < 3; ++a) dv[a] = vs[3 * static_cast<std::size_t>(j) + a] - vs[3 * i + a];
      div += V * dot3(dv, g);
      if (ctx.isFluid(j)) {
        diag += cij;
        if (!dirichlet && surface[j] < 0.5) rows->add(static_cast<PetscInt>(row[j]), -V * cij);
      } else {
        // p_w - p_i = rho0 g . (x_w - x_i) = -rho0 g . x_ij
        wall_term -= cij * rho0 * dot3(c.gravity.data(), xij);
      }
    }
    if (diag <= 0.0) diag = 1.0; // an isolated particle: p = 0
    rows->add(static_cast<PetscInt>(row[i]), V * diag);
    rows->endRow();
    if (dirichlet) continue;
    const double source = rho0 * div / dt + alpha * (rho0 - rho[i]) / (dt * dt);
    // sum_fluid c_ij (p_i - p_j) = -source + sum_wall c_iw (p_w - p_i)
    (*rhs)[k] = V * (-source + wall_term);
  }
}

PetscErrorCode PressureSolver::solve(const IsphContext &ctx, double dt, PetscInt nlocal,
                                     std::int64_t surface_total, SolveReport *report) {
  PetscFunctionBeginUser;
  RowBuffer rows;
  std::vector<double> rhs;
  assemblePressureRows(ctx, dt, &rows, &rhs);
  if (A_) PetscCall(MatDestroy(&A_));
  PetscCall(assembleMatrix(comm_, rows, &A_));
  PetscCall(solver_.setOperator(A_, surface_total == 0));
  Vec b, x;
  PetscCall(MatCreateVecs(A_, &x, &b));
  double *pressure = ctx.store->real(ctx.f->pressure);
  PetscScalar *bb, *xx;
  PetscCall(VecGetArray(b, &bb));
  PetscCall(VecGetArray(x, &xx));
  for (PetscInt k = 0; k < nlocal; ++k) {
    bb[k] = rhs[k];
    xx[k] = pressure[ctx.fluid[k]]; // warm start
  }
  PetscCall(VecRestoreArray(b, &bb));
  PetscCall(VecRestoreArray(x, &xx));
  PetscCall(solver_.solve(b, x, "ppe", ctx.step, report));
  const PetscScalar *sol;
  PetscCall(VecGetArrayRead(x, &sol));
  for (PetscInt k = 0; k < nlocal; ++k) pressure[ctx.fluid[k]] = sol[k];
  PetscCall(VecRestoreArrayRead(x, &sol));
  PetscCall(VecDestroy(&b));
  PetscCall(VecDestroy(&x));
  PetscFunctionReturn(0);
}

void correctVelocity(const IsphContext &ctx, double dt) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  ParticleStore &s = *ctx.store;
  const double *vs = s.real(ctx.f->velocity_star), *pressure = s.real(ctx.f->pressure);
  double *v = s.real(ctx.f->velocity);
  const double V = ctx.volume;
  for (std::size_t i : ctx.fluid) {
    double grad[3] = {0, 0, 0};
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      double xij[3], g[3];
      ctx.pair(i, j, xij);
      correctedGradient(ctx, i, e, xij, g);
      const double dp = ctx.isFluid(j) ? pressure[j] - pressure[i] : -c.rho * dot3(c.gravity.data(), xij);
      for (int a = 0; a < 3; ++a) grad[a] += V * dp * g[a];
    }
    for (int a = 0; a < 3; ++a) v[3 * i + a] = a < c.dim ? vs[3 * i + a] - dt / c.rho * grad[a] : 0.0;
  }
}

void interpolateWallPressure(const IsphContext &ctx) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  ParticleStore &s = *ctx.store;
  double *pressure = s.real(ctx.f->pressure);
  const std::int64_t *kind = s.integer(ctx.f->kind);
  for (std::size_t i = 0; i < s.numOwned(); ++i) {
    if (kind[i] == kFluid) continue;
    double num = 0.0, den = 0.0;
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      if (!ctx.isFluid(j)) continue;
      double xij[3];
      ctx.pair(i, j, xij);
      num += (pressure[j] + c.rho * dot3(c.gravity.data(), xij)) * p.w[e];
      den += p.w[e];
    }
    pressure[i] = den > 0 ? num / den : 0.0;
  }
}

} // namespace granular_isph
