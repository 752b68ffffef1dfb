#include "granular_isph/viscous_solver.hpp"

#include "granular_isph/boundary.hpp"
#include "granular_isph/errors.hpp"
#include "granular_isph/logging.hpp"
#include "granular_isph/viscous_stress.hpp"

#include <algorithm>
#include <cmath>

namespace granular_isph {

ViscousSolver::~ViscousSolver() {
  for (Mat *m : {&A_, &component_matrix_[0], &component_matrix_[1], &coupled_})
    if (*m) MatDestroy(m);
}

void ViscousSolver::setReuse(PetscInt max_operators, double growth) {
  solver_.setReuse(max_operators, growth);
  for (LinearSolver &s : component_solver_) s.setReuse(max_operators, growth);
}

PetscErrorCode ViscousSolver::setUp(MPI_Comm comm, bool coupled, PcMatrix pc_matrix, double pc_threshold,
                                    double jacobi_margin, PetscReal rtol) {
  PetscFunctionBeginUser;
  comm_ = comm;
  PetscCall(solver_.setUp(comm, "visc_", KSPCG, rtol));
  solver_.setPcMatrix(pc_matrix, pc_threshold);
  solver_.setJacobiMargin(jacobi_margin);
  for (LinearSolver &s : component_solver_) {
    // the margin rule is solver_'s: its Jacobi operators are solved in one block for all components
    PetscCall(s.setUp(comm, "visc_", KSPCG, rtol));
    s.setPcMatrix(pc_matrix, pc_threshold);
  }
  if (coupled) {
    // the full-stress term makes the matrix non-symmetric
    PetscCall(coupled_solver_.setUp(comm, "visc_", KSPGMRES, rtol));
    coupled_solver_.setPcMatrix(pc_matrix, pc_threshold);
    coupled_solver_.setJacobiMargin(jacobi_margin);
    coupled_ready_ = true;
  }
  PetscFunctionReturn(0);
}

namespace {
// From the norms of the initial guess's residual, of b and of the reference solution (|v| plus one step
// of gravity): its relative residual, and whether it is accepted (relative residual <= skip_below, or
// within the floor the solve itself would accept).
PetscErrorCode judgeGuess(LinearSolver &solver, PetscReal residual, PetscReal rhs, PetscReal reference,
                          double operator_scale, double skip_below, ViscousReport *report) {
  PetscFunctionBeginUser;
  report->initial_residual = residual / std::max(rhs, 1e-300);
  PetscReal floor;
  PetscCall(solver.residualFloor(reference, operator_scale, &floor));
  report->guess_accepted = report->initial_residual <= skip_below || residual <= floor;
  PetscFunctionReturn(0);
}

// Component d of fluid row k's warm start: the last Picard iterate (same_pattern), else v^n (held in
// velocity_star) plus dt times the particle's last viscous rate where the context has one.
double initialGuess(const IsphContext &ctx, const double *vs, double dt, bool same_pattern, PetscInt k,
                    int d) {
  const std::size_t i = ctx.fluid[static_cast<std::size_t>(k)];
  return same_pattern || !ctx.viscous_rate ? vs[3 * i + d] : vs[3 * i + d] + dt * ctx.viscous_rate[3 * i + d];
}
} // namespace

void ViscousSolver::wallForces(const IsphContext &ctx, double *force) const {
  viscousWallForces(ctx, force);
  if (!grad_nu_.empty()) transposeStressWallForces(ctx, grad_nu_, force);
}

void assembleViscousRows(const IsphContext &ctx, double dt, RowBuffer *rows, std::vector<double> *rhs,
                         std::vector<double> *diagonal_shift) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *x = s.real(ctx.f->position), *v = s.real(ctx.f->velocity);
  const double *lagged = s.real(ctx.f->velocity_star);
  const double *normal = s.real(ctx.f->wall_normal), *depth = s.real(ctx.f->wall_depth);
  const std::int64_t *row = s.integer(ctx.f->fluid_row);
  const bool no_slip = c.wall_slip == WallSlip::NoSlip;
  const int dim = c.dim;
  const double V = ctx.volume;
  rows->clear();
  rows->reserve(ctx.fluid.size(), p.j.size());
  const PetscInt first = ctx.fluid.empty() ? 0 : static_cast<PetscInt>(row[ctx.fluid[0]]);
  rows->setColumnRange(first, first + static_cast<PetscInt>(ctx.fluid.size()));
  rhs->assign(3 * ctx.fluid.size(), 0.0);
  if (diagonal_shift) diagonal_shift->assign(dim * ctx.fluid.size(), 0.0);
  // the hot loop's arrays in locals: the row buffer's stores would make the compiler reload them
  // through ctx for every pair
  const std::int64_t *kind = s.integer(ctx.f->kind);
  const int *neighbour = p.j.data();
  const double *F = p.f.data();
  const double laplacian_scale = ctx.laplacian_scale, eta2 = ctx.eta2;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    // wall sums of the tangential term dt a beta (I - n n)(v_i - v_w): its diagonal part per component,
    // and the cross-component part, which goes to the right-hand side with the lagged velocity
    double diag = 1.0, wall[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, wall_rhs[3] = {0, 0, 0};
    double implicit[3] = {0, 0, 0}; // the implicit diagonal D of the wall term per component
    const std::int64_t begin = p.begin(i), end = p.end(i);
    const auto room = static_cast<std::size_t>(end - begin);
    OrderedRow out(rows, room, static_cast<PetscInt>(row[i]));
    for (auto e = begin; e < end; ++e) {
      const int j = neighbour[e];
      // as ctx.pair, ctx.laplacianWeight and ctx.pairNu
      double xij[3], r2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        xij[a] = x[3 * i + a] - x[3 * static_cast<std::size_t>(j) + a];
        r2 += xij[a] * xij[a];
      }
      const bool fluid = kind[j] == kFluid;
      const double nu_ij = !ctx.viscosity ? c.nu
                           : fluid ? pairViscosity(c.rheo.viscosity_mean, ctx.viscosity[i], ctx.viscosity[j])
                                   : ctx.viscosity[i];
      const double a = nu_ij * (-2.0 * laplacian_scale * V * F[e] * r2 / (r2 + eta2));
      if (fluid) {
        diag += dt * a;
        out.add(static_cast<PetscInt>(row[j]), -V * dt * a);
      } else if (no_slip) {
        const double *n = &normal[3 * j];
        const double w = dt * a * noSlipFactor(&x[3 * i], &x[3 * j], n, depth[j], c.wall_beta_max, c.dx);
        double vt[3];
        tangentialPart(n, &v[3 * j], vt);
        const double n1 = std::fabs(n[0]) + std::fabs(n[1]) + std::fabs(n[2]);
        for (int b = 0; b < 3; ++b) {
          wall_rhs[b] += w * vt[b];
          for (int d = 0; d < 3; ++d) wall[b][d] += w * ((b == d ? 1.0 : 0.0) - n[b] * n[d]);
          // D_b = W_bb + sum_{d != b} |W_bd|: D - W is diagonally dominant, hence >= 0, so lagging it
          // keeps every mode's amplification in (0, 1] (exact, W = D, for walls along the axes)
          implicit[b] += w * (1.0 - n[b] * n[b] + std::fabs(n[b]) * (n1 - std::fabs(n[b])));
        }
      }
    }
    // the matrix is component 0's; the others differ from it on the diagonal only
    out.close(V * (diag + implicit[0]));
    const double *grad_p = &ctx.old_pressure_gradient[3 * k];
    for (int d = 0; d < dim; ++d) {
      if (diagonal_shift) (*diagonal_shift)[dim * k + d] = V * (implicit[d] - implicit[0]);
      // the rest, (D - W) v, with the lagged velocity
      double cross = implicit[d] * lagged[3 * i + d];
      for (int b = 0; b < dim; ++b) cross -= wall[d][b] * lagged[3 * i + b];
      (*rhs)[3 * k + d] = V * (v[3 * i + d] + dt * (c.gravity[d] - grad_p[d] / c.rho) + wall_rhs[d] + cross);
    }
  }
}

void viscousWallForces(const IsphContext &ctx, double *force) {
  const Config &c = *ctx.config;
  if (c.wall_slip != WallSlip::NoSlip) return;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *x = s.real(ctx.f->position), *vs = s.real(ctx.f->velocity_star);
  const double *v = s.real(ctx.f->velocity);
  const double *normal = s.real(ctx.f->wall_normal), *depth = s.real(ctx.f->wall_depth);
  const double *mass = s.real(ctx.f->mass);
  for (std::size_t i : ctx.fluid)
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      if (ctx.isFluid(j)) continue;
      double xij[3];
      const double a = ctx.pairNu(i, j) * ctx.laplacianWeight(e, ctx.pair(i, j, xij));
      const double beta = noSlipFactor(&x[3 * i], &x[3 * j], &normal[3 * j], depth[j], c.wall_beta_max, c.dx);
      // the reaction of the wall term m_i a beta (I - n n)(v_j - v*_i) of particle i's momentum balance;
      // v_j is the wall's own velocity, as in the matrix: a ghost wall's velocity_star is the halo's
      // copy of v_w + dt g (removeOldPressureGradient), not the wall velocity
      double rel[3], rel_t[3];
      for (int d = 0; d < 3; ++d) rel[d] = vs[3 * i + d] - v[3 * j + d];
      tangentialPart(&normal[3 * j], rel, rel_t);
      for (int d = 0; d < c.dim; ++d) force[3 * j + d] += mass[i] * a * beta * rel_t[d];
    }
}

PetscErrorCode ViscousSolver::predictExplicit(const IsphContext &ctx, double dt) {
  PetscFunctionBeginUser;
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  ParticleStore &s = *ctx.store;
  const double *x = s.real(ctx.f->position), *v = s.real(ctx.f->velocity);
  const double *normal = s.real(ctx.f->wall_normal), *depth = s.real(ctx.f->wall_depth);
  double *vs = s.real(ctx.f->velocity_star);
  const bool no_slip = c.wall_slip == WallSlip::NoSlip;
  const bool full_stress = ctx.viscosity && c.rheo.viscous_stress == ViscousStress::Full;
  grad_nu_.clear();
  if (full_stress) viscosityGradients(ctx, &grad_nu_);
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    double acc[3];
    if (full_stress) {
      for (double &a : acc) a = 0.0;
      addTransposeStress(ctx, v, k, grad_nu_, acc);
    }
    for (int d = 0; d < 3; ++d)
      acc[d] = (full_stress ? acc[d] : 0.0) + c.gravity[d] - ctx.old_pressure_gradient[3 * k + d] / c.rho;
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      double xij[3];
      const double a = ctx.pairNu(i, j) * ctx.laplacianWeight(e, ctx.pair(i, j, xij));
      if (ctx.isFluid(j)) {
        for (int d = 0; d < 3; ++d) acc[d] += a * (v[3 * j + d] - v[3 * i + d]);
      } else if (no_slip) {
        const double beta =
            noSlipFactor(&x[3 * i], &x[3 * j], &normal[3 * j], depth[j], c.wall_beta_max, c.dx);
        double rel[3], rel_t[3];
        for (int d = 0; d < 3; ++d) rel[d] = v[3 * j + d] - v[3 * i + d];
        tangentialPart(&normal[3 * j], rel, rel_t);
        for (int d = 0; d < 3; ++d) acc[d] += a * beta * rel_t[d];
      }
    }
    for (int d = 0; d < 3; ++d) vs[3 * i + d] = d < c.dim ? v[3 * i + d] + dt * acc[d] : 0.0;
  }
  PetscFunctionReturn(0);
}

PetscErrorCode ViscousSolver::predict(const IsphContext &ctx, double dt, PetscInt nlocal, bool same_pattern,
                                      double skip_below, ViscousReport *report) {
  PetscFunctionBeginUser;
  ParticleStore &s = *ctx.store;
  const double *v = s.real(ctx.f->velocity);
  double *vs = s.real(ctx.f->velocity_star);
  // walls keep their own velocity; fluid velocity_star holds the initial guess
  const std::int64_t *kind = s.integer(ctx.f->kind);
  for (std::size_t i = 0; i < s.numOwned(); ++i)
    if (kind[i] != kFluid)
      for (int d = 0; d < 3; ++d) vs[3 * i + d] = v[3 * i + d];
  *report = ViscousReport{};
  if (ctx.config->viscosity_scheme == ViscosityScheme::Explicit) {
    PetscCall(predictExplicit(ctx, dt));
    PetscFunctionReturn(0);
  }
  if (ctx.viscosity && ctx.config->rheo.viscous_stress == ViscousStress::Full) {
    PetscCall(predictCoupled(ctx, dt, nlocal, same_pattern, skip_below, report));
    PetscFunctionReturn(0);
  }
  grad_nu_.clear();
  std::vector<double> rhs, shift;
  PetscCall(PetscLogEventBegin(stepEvents().visc_rows, 0, 0, 0, 0));
  assembleViscousRows(ctx, dt, &rows_, &rhs, &shift);
  PetscCall(PetscLogEventEnd(stepEvents().visc_rows, 0, 0, 0, 0));
  const RowStats stats = rows_.stats(); // the dominance margin, without reading the matrix again
  if (same_pattern && A_) {
    // a Picard iteration: the pairs are those of the last call, only the values change
    PetscCall(updateMatrixValues(rows_, A_));
  } else {
    if (A_) PetscCall(MatDestroy(&A_));
    PetscCall(assembleMatrix(comm_, &rows_, &A_));
    ++pattern_;
  }
  // a Picard iteration keeps the rows of the last call
  std::vector<PetscInt> same_rows;
  if (same_pattern) {
    PetscInt first_row;
    PetscCall(MatGetOwnershipRange(A_, &first_row, nullptr));
    for (PetscInt k = 0; k < nlocal; ++k) same_rows.push_back(first_row + k);
  }
  const std::vector<PetscInt> *rows_before =
      same_pattern ? &same_rows : (ctx.rows_before.empty() ? nullptr : &ctx.rows_before);
  PetscCall(solver_.setOperator(A_, false, rows_before, &stats));
  const int dim = ctx.config->dim;
  // component d's operator is A_d = A_ + diag(s_d), s_d = D_d - D_0 (assembleViscousRows; s_0 = 0)
  std::vector<Vec> b(dim), x(dim), s_d(dim);
  Vec residual;
  PetscCall(MatCreateVecs(A_, &residual, nullptr));
  const double vref = ctx.config->gravityMagnitude() * dt; // the speed gravity gives in one step
  double norms[3] = {0.0, 0.0, 0.0}; // |b - A_d x0|^2, |b|^2 and |x0 + vref|^2 over the components
  for (int d = 0; d < dim; ++d) {
    PetscCall(VecDuplicate(residual, &b[d]));
    PetscCall(VecDuplicate(residual, &x[d]));
    PetscCall(VecDuplicate(residual, &s_d[d]));
    PetscScalar *bb, *xx, *ss;
    PetscCall(VecGetArray(b[d], &bb));
    PetscCall(VecGetArray(x[d], &xx));
    PetscCall(VecGetArray(s_d[d], &ss));
    for (PetscInt k = 0; k < nlocal; ++k) {
      bb[k] = rhs[3 * k + d];
      xx[k] = initialGuess(ctx, vs, dt, same_pattern, k, d);
      ss[k] = shift[dim * k + d];
    }
    PetscCall(VecRestoreArray(b[d], &bb));
    PetscCall(VecRestoreArray(x[d], &xx));
    PetscCall(VecRestoreArray(s_d[d], &ss));
    if (skip_below < 0) continue; // only a Picard iteration asks for the initial residual
    PetscCall(MatMult(A_, x[d], residual));
    PetscCall(VecAYPX(residual, -1.0, b[d]));
    {
      // b - A_d x0 = b - A_ x0 - s_d x0
      PetscScalar *rr;
      const PetscScalar *xx0, *sd;
      PetscCall(VecGetArray(residual, &rr));
      PetscCall(VecGetArrayRead(x[d], &xx0));
      PetscCall(VecGetArrayRead(s_d[d], &sd));
      for (PetscInt k = 0; k < nlocal; ++k) rr[k] -= sd[k] * xx0[k];
      PetscCall(VecRestoreArrayRead(s_d[d], &sd));
      PetscCall(VecRestoreArrayRead(x[d], &xx0));
      PetscCall(VecRestoreArray(residual, &rr));
    }
    PetscReal rn, bn;
    PetscCall(VecNorm(residual, NORM_2, &rn));
    PetscCall(VecNorm(b[d], NORM_2, &bn));
    norms[0] += rn * rn;
    norms[1] += bn * bn;
    PetscCall(VecCopy(x[d], residual));
    PetscCall(VecShift(residual, vref));
    PetscCall(VecNorm(residual, NORM_2, &rn));
    norms[2] += rn * rn;
  }
  if (skip_below >= 0) {
    PetscCall(judgeGuess(solver_, std::sqrt(norms[0]), std::sqrt(norms[1]), std::sqrt(norms[2]), ctx.volume,
                         skip_below, report));
  }
  const bool solve = !report->guess_accepted;
  if (solve && solver_.usingJacobi()) {
    // all components in one block Jacobi-CG: one pass over A_ per iteration instead of one per
    // component, each component's own diagonal added to the product and to its Jacobi preconditioner
    // (the margin rule judged A_ = A_0: the components' rows differ only at walls, where the wall term
    // adds to the margin, so the smallest margin, of the interior rows, is the same for all)
    std::vector<Vec> reference(dim);
    for (int d = 0; d < dim; ++d) {
      PetscCall(VecDuplicate(residual, &reference[d]));
      PetscCall(VecCopy(x[d], reference[d]));
      PetscCall(VecShift(reference[d], vref));
    }
    std::vector<SolveReport> r;
    PetscCall(solver_.solveJacobiBlock(b, x, reference, "visc", ctx.step, &r, ctx.volume, &s_d));
    for (int d = 0; d < dim; ++d) {
      report->iterations += r[d].iterations;
      report->residual = std::max(report->residual, r[d].residual);
      PetscCall(VecDestroy(&reference[d]));
    }
  }
  if (solve && !solver_.usingJacobi()) {
    // one solve per component, each with its own operator A_d and preconditioner: built from A_0 for
    // all, the normal component's solve at a wall took twice the iterations (the column collapse)
    for (int d = 0; d < dim; ++d) {
      LinearSolver &solver = d == 0 ? solver_ : component_solver_[d - 1];
      if (d > 0) {
        PetscCall(PetscLogEventBegin(stepEvents().visc_components, 0, 0, 0, 0));
        Mat &A_d = component_matrix_[d - 1];
        if (same_pattern && A_d) {
          PetscCall(MatCopy(A_, A_d, SAME_NONZERO_PATTERN));
        } else {
          if (A_d) PetscCall(MatDestroy(&A_d));
          PetscCall(MatDuplicate(A_, MAT_COPY_VALUES, &A_d));
        }
        PetscCall(MatGetDiagonal(A_, residual));
        PetscCall(VecAXPY(residual, 1.0, s_d[d]));
        PetscCall(MatDiagonalSet(A_d, residual, INSERT_VALUES));
        PetscCall(PetscLogEventEnd(stepEvents().visc_components, 0, 0, 0, 0));
        // rows_before is valid for this solver only when its last operator had the rows of the last
        // predict (it was not skipped by a block Jacobi solve or an accepted guess since)
        const bool in_sync = component_pattern_ == (same_pattern ? pattern_ : pattern_ - 1);
        PetscCall(solver.setOperator(A_d, false, in_sync ? rows_before : nullptr));
      }
      // size of the solution: |v^n| plus the velocity gravity gives in one step
      PetscCall(VecCopy(x[d], residual));
      PetscCall(VecShift(residual, vref));
      SolveReport r;
      // A = V (I + dt nu K) with K a Laplacian: a smooth velocity sees A ~ V. |A|_inf would be far too
      // large where the viscosity is high and let the solve stop before the Picard residual is met
      PetscCall(solver.solve(b[d], x[d], residual, "visc", ctx.step, &r, ctx.volume));
      report->iterations += r.iterations;
      report->residual = std::max(report->residual, r.residual);
    }
    component_pattern_ = pattern_;
  }
  for (int d = 0; d < dim; ++d) {
    if (solve) {
      const PetscScalar *sol;
      PetscCall(VecGetArrayRead(x[d], &sol));
      for (PetscInt k = 0; k < nlocal; ++k) vs[3 * ctx.fluid[k] + d] = sol[k];
      PetscCall(VecRestoreArrayRead(x[d], &sol));
    }
    for (Vec *vec : {&b[d], &x[d], &s_d[d]}) PetscCall(VecDestroy(vec));
  }
  PetscCall(VecDestroy(&residual));
  PetscFunctionReturn(0);
}

PetscErrorCode ViscousSolver::predictCoupled(const IsphContext &ctx, double dt, PetscInt nlocal,
                                             bool same_pattern, double skip_below, ViscousReport *report) {
  PetscFunctionBeginUser;
  PetscCheck(coupled_ready_, comm_, PETSC_ERR_ORDER, "the coupled viscous solver was not set up");
  ParticleStore &s = *ctx.store;
  double *vs = s.real(ctx.f->velocity_star);
  const int dim = ctx.config->dim;
  viscosityGradients(ctx, &grad_nu_);
  RowBuffer rows;
  std::vector<double> rhs;
  assembleCoupledViscousRows(ctx, dt, grad_nu_, &rows, &rhs);
  if (same_pattern && coupled_) {
    PetscCall(updateMatrixValues(rows, coupled_));
  } else {
    if (coupled_) PetscCall(MatDestroy(&coupled_));
    PetscCall(assembleMatrix(comm_, &rows, &coupled_));
  }
  // BoomerAMG from the whole coupled matrix: from its Laplacian part alone GMRES stagnated at step 1
  // of the column collapse (docs/theory.md 10.3)
  PetscCall(coupled_solver_.setOperator(coupled_, false));
  Vec b, x, reference;
  PetscCall(MatCreateVecs(coupled_, &x, &b));
  PetscCall(VecDuplicate(x, &reference));
  PetscScalar *bb, *xx;
  PetscCall(VecGetArray(b, &bb));
  PetscCall(VecGetArray(x, &xx));
  for (PetscInt k = 0; k < nlocal; ++k)
    for (int d = 0; d < dim; ++d) {
      bb[dim * k + d] = rhs[dim * k + d];
      xx[dim * k + d] = initialGuess(ctx, vs, dt, same_pattern, k, d);
    }
  PetscCall(VecRestoreArray(b, &bb));
  PetscCall(VecRestoreArray(x, &xx));
  const double vref = ctx.config->gravityMagnitude() * dt; // the speed gravity gives in one step
  if (skip_below >= 0) {
    PetscCall(MatMult(coupled_, x, reference));
    PetscCall(VecAYPX(reference, -1.0, b));
    PetscReal rn, bn, xn;
    PetscCall(VecNorm(reference, NORM_2, &rn));
    PetscCall(VecNorm(b, NORM_2, &bn));
    PetscCall(VecCopy(x, reference));
    PetscCall(VecShift(reference, vref));
    PetscCall(VecNorm(reference, NORM_2, &xn));
    PetscCall(judgeGuess(coupled_solver_, rn, bn, xn, ctx.volume, skip_below, report));
  }
  if (!report->guess_accepted) {
    PetscCall(VecCopy(x, reference));
    PetscCall(VecShift(reference, vref)); // as in predict: |v^n| plus one step of gravity
    SolveReport r;
    PetscCall(coupled_solver_.solve(b, x, reference, "visc", ctx.step, &r, ctx.volume));
    report->iterations = r.iterations;
    report->residual = r.residual;
    const PetscScalar *sol;
    PetscCall(VecGetArrayRead(x, &sol));
    for (PetscInt k = 0; k < nlocal; ++k)
      for (int d = 0; d < dim; ++d) vs[3 * ctx.fluid[k] + d] = sol[dim * k + d];
    PetscCall(VecRestoreArrayRead(x, &sol));
  }
  for (Vec *v : {&b, &x, &reference}) PetscCall(VecDestroy(v));
  PetscFunctionReturn(0);
}

} // namespace granular_isph
