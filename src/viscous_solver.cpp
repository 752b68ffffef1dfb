#include "granular_isph/viscous_solver.hpp"

#include "granular_isph/boundary.hpp"
#include "granular_isph/errors.hpp"
#include "granular_isph/logging.hpp"
#include "granular_isph/viscous_stress.hpp"
#include "viscous_rows.hpp"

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
  PetscBool ksp_type = PETSC_FALSE, pc_type = PETSC_FALSE;
  PetscCall(PetscOptionsHasName(nullptr, "visc_", "-ksp_type", &ksp_type));
  PetscCall(PetscOptionsHasName(nullptr, "visc_", "-pc_type", &pc_type));
  user_solver_ = ksp_type || pc_type ? PETSC_TRUE : PETSC_FALSE;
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

PetscErrorCode ViscousSolver::predictMatrixFree(const IsphContext &ctx, double dt, ViscousReport *report,
                                                bool *solved) {
  PetscFunctionBeginUser;
  *solved = false;
  PetscCall(PetscLogEventBegin(stepEvents().visc_jacobi, 0, 0, 0, 0));
  const int dim = ctx.config->dim;
  double *vs = ctx.store->real(ctx.f->velocity_star);
  const double *v = ctx.store->real(ctx.f->velocity);
  const std::size_t n = ctx.fluid.size();
  sweep_out_.resize(3 * n);
  // the first sweep starts from the matrix path's guess (initialGuess), v^n + dt times the particle's
  // last viscous rate, on the ghosts too (the halo copies both)
  const double *x0 = v;
  if (ctx.viscous_rate) {
    guess_.resize(3 * ctx.store->numLocal());
    for (std::size_t q = 0; q < guess_.size(); ++q) guess_[q] = v[q] + dt * ctx.viscous_rate[q];
    x0 = guess_.data();
  }
  JacobiSweepNorms norms;
  // A sweep without kept coefficients builds the rows again (about 3 times a sweep that reads them);
  // keeping them costs one write a pair and their memory (160 MB at 400k particles, faulted in at the
  // first step that keeps them). Water needs one sweep a step at the default rtol, and two at the
  // first step, whose guess has no rate yet: the coefficients are kept from a step's third sweep on,
  // and from its first when the last step needed two or more (the first solve's count does not count).
  buildViscousJacobiSystem(ctx, dt, x0, last_sweeps_ >= 2, &jacobi_, sweep_out_.data(), &norms);
  // summed: the sweep's |b - A x|^2, |b|^2 and |x' - x|^2 per component, |x_ref|^2 (x_ref = v^n plus
  // the speed gravity gives in one step: the solve's floor is the matrix path's, rtol V |x_ref|,
  // LinearSolver::solve) and sum_i off_i^2; the largest: -margin (the smallest margin), off_i and the
  // changes |x' - x| per component
  const double vref = ctx.config->gravityMagnitude() * dt;
  double sums[13] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, jacobi_.off_squared};
  for (std::size_t i : ctx.fluid)
    for (int d = 0; d < dim; ++d) sums[9 + d] += (x0[3 * i + d] + vref) * (x0[3 * i + d] + vref);
  double largest[5] = {-jacobi_.min_margin, jacobi_.off_max, 0, 0, 0};
  // count: the leading sums to reduce (a later sweep's first 9; the others do not change)
  const auto reduceSweep = [&](int count) -> PetscErrorCode {
    PetscFunctionBeginUser;
    for (int d = 0; d < 3; ++d) {
      sums[d] = norms.residual2[d];
      sums[3 + d] = norms.rhs2[d];
      sums[6 + d] = norms.change2[d];
      largest[2 + d] = norms.change_max[d];
    }
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, sums, count, MPI_DOUBLE, MPI_SUM, comm_));
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, largest, 5, MPI_DOUBLE, MPI_MAX, comm_));
    PetscFunctionReturn(0);
  };
  PetscCall(reduceSweep(13));
  const double margin = -largest[0], off_norm = std::sqrt(sums[12]), off_max = largest[1];
  PetscReal rtol;
  PetscCall(KSPGetTolerances(solver_.ksp(), &rtol, nullptr, nullptr, nullptr));
  PetscReal floor[3] = {0, 0, 0};
  for (int d = 0; d < dim; ++d)
    PetscCall(solver_.residualFloor(std::sqrt(sums[9 + d]), ctx.volume, &floor[d]));
  // Two digits a sweep at the rule's default (0.99) meet rtol 1e-8 in 4-5 sweeps; a lower rule takes
  // more, and past this count the matrix path is the better solver.
  const int max_sweeps = 50;
  bool converged = false;
  double residual = 0.0;
  int sweep = 1, row_builds = 1;
  for (; margin >= matrix_free_margin_; ++sweep) {
    // the residual of the start and the change to the returned iterate: a NaN in either is in a sum
    PetscCheck(
        std::isfinite(sums[0] + sums[1] + sums[2] + sums[6] + sums[7] + sums[8]), comm_, kSolveFailed,
        "step %lld: the visc solve failed: a non-finite residual in matrix-free Jacobi sweep %d; the last "
        "good output is intact. Try a smaller -dt, or -visc_matrix_free_margin 0 (the matrix path)",
        ctx.step, sweep);
    for (std::size_t k = 0; k < n; ++k)
      for (int d = 0; d < dim; ++d) vs[3 * ctx.fluid[k] + d] = sweep_out_[3 * k + d];
    // the iterate returned is the sweep's. Converged: the residual of the iterate the sweep started from
    // (measured; the returned one is closer still) or the bound on the returned one's
    // (JacobiSweepNorms) meets the matrix path's test; the bound often saves a sweep
    converged = true;
    residual = 0.0;
    for (int d = 0; d < dim; ++d) {
      const double bound = std::min(largest[2 + d] * off_norm, off_max * std::sqrt(sums[6 + d]));
      const double r = std::min(std::sqrt(sums[d]), bound);
      residual = std::max(residual, r);
      converged = converged && r <= std::max(rtol * std::sqrt(sums[3 + d]), floor[d]);
    }
    if (converged || sweep == max_sweeps) break;
    PetscCall(refresh_ghosts_());
    norms = JacobiSweepNorms{};
    if (jacobi_.coefficient.empty()) {
      // no coefficients kept: the rows again, with the sweep from the iterate; their wall terms lag
      // v^n (velocity_star of the row itself) as the first build's did
      guess_.assign(vs, vs + 3 * ctx.store->numLocal());
      for (std::size_t i : ctx.fluid)
        for (int d = 0; d < 3; ++d) vs[3 * i + d] = v[3 * i + d];
      buildViscousJacobiSystem(ctx, dt, guess_.data(), sweep + 1 >= 3, &jacobi_, sweep_out_.data(), &norms);
      ++row_builds;
    } else {
      viscousJacobiSweep(ctx, jacobi_, vs, sweep_out_.data(), &norms);
    }
    PetscCall(reduceSweep(9));
  }
  PetscCall(PetscLogEventEnd(stepEvents().visc_jacobi, 0, 0, 0, 0));
  if (!converged) {
    // back to v^n (the matrix path lags its wall terms on velocity_star) and to the matrix for the rest
    // of the run: near the rule the two paths could otherwise alternate, every other step paying this
    // pass in vain
    for (std::size_t i : ctx.fluid)
      for (int d = 0; d < 3; ++d) vs[3 * i + d] = v[3 * i + d];
    PetscCall(
        PetscInfo_Private(PETSC_FUNCTION_NAME, nullptr,
                          "visc: matrix-free Jacobi not taken at step %lld (margin %g, rule %g, %d sweeps)\n",
                          ctx.step, margin, matrix_free_margin_, sweep));
    matrix_free_margin_ = 0.0; // the rule is off for the rest of the run
    PetscFunctionReturn(0);
  }
  *solved = true;
  last_sweeps_ = last_sweeps_ == 0 ? 1 : sweep;
  report->matrix_free = true;
  report->row_builds = row_builds;
  report->iterations = static_cast<PetscInt>(dim * sweep);
  report->residual = residual;
  // the matrix path's preconditioners belong to an older operator now
  discardPreconditioners();
  PetscFunctionReturn(0);
}

void ViscousSolver::wallForces(const IsphContext &ctx, double *force) const {
  viscousWallForces(ctx, force);
  if (!grad_nu_.empty()) transposeStressWallForces(ctx, grad_nu_, force);
}

void assembleViscousRows(const IsphContext &ctx, double dt, RowBuffer *rows, std::vector<double> *rhs,
                         std::vector<double> *diagonal_shift) {
  const std::int64_t *row = ctx.store->integer(ctx.f->fluid_row);
  const int dim = ctx.config->dim;
  rows->clear();
  rows->reserve(ctx.fluid.size(), ctx.pairs->j.size());
  const PetscInt first = ctx.fluid.empty() ? 0 : static_cast<PetscInt>(row[ctx.fluid[0]]);
  rows->setColumnRange(first, first + static_cast<PetscInt>(ctx.fluid.size()));
  rhs->assign(3 * ctx.fluid.size(), 0.0);
  if (diagonal_shift) diagonal_shift->assign(dim * ctx.fluid.size(), 0.0);
  struct MatrixRows {
    RowBuffer *rows;
    const std::int64_t *row_of;
    std::vector<double> *rhs, *shift;
    int dim;
    void row(std::size_t k, std::size_t i, const ViscousEntry *entries, std::size_t count, double diagonal,
             const double *s, const double *b) {
      OrderedRow out(rows, count, static_cast<PetscInt>(row_of[i]));
      for (std::size_t q = 0; q < count; ++q)
        out.add(static_cast<PetscInt>(row_of[entries[q].neighbour]), entries[q].value);
      out.close(diagonal);
      for (int d = 0; d < dim; ++d) {
        if (shift) (*shift)[dim * k + d] = s[d];
        (*rhs)[3 * k + d] = b[d];
      }
    }
  } sink{rows, row, rhs, diagonal_shift, dim};
  forEachViscousRow(ctx, dt, sink);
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
  // a constant viscosity's system, solved as it comes (no Picard iterate to judge): matrix-free while
  // the rule is on (its sweeps measure the step's margin and turn it off below the rule)
  if (matrix_free_margin_ > 0 && !user_solver_ && refresh_ghosts_ && !ctx.viscosity && !same_pattern &&
      skip_below < 0) {
    bool solved = false;
    PetscCall(predictMatrixFree(ctx, dt, report, &solved));
    if (solved) PetscFunctionReturn(0);
  }
  std::vector<double> rhs, shift;
  const bool new_pattern = !(same_pattern && A_);
  // the last matrix goes first, so that its memory serves the new rows (PressureSolver::solve)
  if (new_pattern) PetscCall(solver_.releaseOperator(&A_));
  PetscCall(PetscLogEventBegin(stepEvents().visc_rows, 0, 0, 0, 0));
  assembleViscousRows(ctx, dt, &rows_, &rhs, &shift);
  PetscCall(PetscLogEventEnd(stepEvents().visc_rows, 0, 0, 0, 0));
  const RowStats stats = rows_.stats(); // the matrix's norm, without reading it again
  if (!new_pattern) {
    // a Picard iteration: the pairs are those of the last call, only the values change
    PetscCall(updateMatrixValues(rows_, A_));
  } else {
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
