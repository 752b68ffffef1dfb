#pragma once
// The viscous predictor, eq. (8) of the method (SUMMARY.md): for every fluid particle i
//   (1 + dt sum_j a_ij) v*_i - dt sum_{j fluid} a_ij v*_j = v^n_i + dt g + dt sum_{j wall} a_ij beta_ij
//   v_wall,j
// with a_ij = nu_ij c_ij >= 0 (nu_ij the pair viscosity, IsphContext::pairNu) (c_ij the Morris Laplacian
// weight) and, for wall neighbours, the no-slip factor beta_ij on the diagonal (free slip drops wall pairs).
// Rows are scaled by V_i, so the matrix is symmetric and an M-matrix (positive diagonal, non-positive
// off-diagonal, diagonally dominant): the implicit step is unconditionally stable. The wall term acts on
// the tangential velocity only, so the components' matrices differ on the diagonal of the wall rows
// (assembleViscousRows): with Jacobi (the margin rule) all components are solved in one block
// Jacobi-CG, each with its own diagonal; with BoomerAMG each component has its own preconditioner,
// reused over steps. KSP prefix visc_
// (default CG + BoomerAMG, warm start from v^n).
//
// With a varying viscosity and -viscous_stress full the operator is div(2 nu D') instead
// (viscous_stress.hpp): one system for all components, rows interlaced, default GMRES + BoomerAMG.
//
// The explicit scheme (-viscosity_scheme explicit) evaluates the same operator at v^n; it exists only
// to measure what implicit buys, and stops when it detects its own instability.
#include "granular_isph/isph_context.hpp"
#include "granular_isph/linear_system.hpp"
#include "granular_isph/viscous_jacobi.hpp"

#include <functional>

namespace granular_isph {

struct ViscousReport {
  PetscInt iterations = 0;  // summed over the components
  PetscReal residual = 0.0; // largest final residual of the components
  // |b - A x0| / |b| of the initial guess over all components (implicit scheme, measured only when
  // asked): with x0 the last Picard iterate and A, b from its viscosity, the nonlinear residual
  PetscReal initial_residual = 0.0;
  // the initial guess was accepted and nothing solved: its relative residual is <= skip_below, or
  // within the floor the linear solves accept (rtol V |v_ref|, LinearSolver::residualFloor), which no
  // Picard iterate can get below
  bool guess_accepted = false;
  bool matrix_free = false; // solved by the matrix-free Jacobi sweeps (iterations: sweeps x dim)
  int row_builds = 0;       // matrix-free: the sweeps that built the rows (the others read kept ones)
};

class ViscousSolver {
public:
  // coupled: the scene has a varying viscosity and the full stress (the coupled system is set up too).
  // rtol: the default relative tolerance (-visc_ksp_rtol overrides it).
  PetscErrorCode setUp(MPI_Comm comm, bool coupled, PcMatrix pc_matrix, double pc_threshold,
                       double jacobi_margin, PetscReal rtol);
  // Writes velocity_star for the owned particles (walls: their own velocity), starting from the fluid's
  // velocity_star as the initial guess. same_pattern: the pairs are those of the last call (a Picard
  // iteration), so the matrix keeps its structure and only its values are refilled. skip_below >= 0
  // measures the initial guess's relative residual (ViscousReport::initial_residual), and when it is
  // <= skip_below or within the solves' own floor (a converged Picard iterate) nothing is solved
  // (ViscousReport::guess_accepted); < 0: no measurement, always solve.
  PetscErrorCode predict(const IsphContext &ctx, double dt, PetscInt nlocal_rows, bool same_pattern,
                         double skip_below, ViscousReport *report);
  // The matrix of the last implicit predict (for tests); owned by the solver.
  Mat matrix() const { return A_; }
  LinearSolver &linearSolver() { return solver_; }
  // The next predictor builds fresh preconditioners (a retried step).
  void discardPreconditioners() {
    for (LinearSolver *s : {&solver_, &component_solver_[0], &component_solver_[1], &coupled_solver_})
      s->discardPreconditioner();
  }
  // Preconditioner reuse (LinearSolver::setReuse) for every component's solver.
  void setReuse(PetscInt max_operators, double growth);
  // The matrix-free Jacobi solve (viscous_jacobi.hpp) of a constant-viscosity scene while its rows have
  // a dominance margin >= `margin` (measured by the sweeps' own pass; the first step below it hands this
  // step and the rest of the run to the matrix; 0: never); refresh_ghosts gathers velocity_star to the
  // ghosts, between the sweeps. A given -visc_ksp_type or -visc_pc_type keeps the matrix.
  void setMatrixFree(double margin, std::function<PetscErrorCode()> refresh_ghosts) {
    matrix_free_margin_ = margin;
    refresh_ghosts_ = std::move(refresh_ghosts);
  }
  // The block solve's preconditioner (LinearSolver::setBlockSsor).
  void setBlockSsor(bool ssor, double omega) { solver_.setBlockSsor(ssor, omega); }
  // Adds to `force` the viscous force on each wall particle in the last predict (viscousWallForces,
  // plus the full-stress term when it was used).
  void wallForces(const IsphContext &ctx, double *force) const;
  ~ViscousSolver();

private:
  PetscErrorCode predictExplicit(const IsphContext &ctx, double dt);
  // solved: false when the margin was below the rule or the sweeps did not converge; velocity_star is
  // then as it was and the matrix path solves this step and the rest of the run
  PetscErrorCode predictMatrixFree(const IsphContext &ctx, double dt, ViscousReport *report, bool *solved);
  PetscErrorCode predictCoupled(const IsphContext &ctx, double dt, PetscInt nlocal, bool same_pattern,
                                double skip_below, ViscousReport *report);
  MPI_Comm comm_ = MPI_COMM_NULL;
  LinearSolver solver_;
  Mat A_ = nullptr; // component 0's operator (the others: A_ plus their diagonal shift)
  RowBuffer rows_;  // its arrays go to the matrix; the sort buffers are kept
  // BoomerAMG path: components 1 and 2 with their own operator and preconditioner (reused like
  // solver_'s); pattern_ counts A_'s patterns, component_pattern_ is the one they last saw
  LinearSolver component_solver_[2];
  Mat component_matrix_[2] = {nullptr, nullptr};
  long long pattern_ = 0, component_pattern_ = -1;
  LinearSolver coupled_solver_;
  Mat coupled_ = nullptr;
  bool coupled_ready_ = false;
  std::vector<double> grad_nu_; // of the last coupled or explicit predict, for the wall forces
  // the matrix-free rule (setMatrixFree); 0 once a step fell below it: the matrix for the rest of the run
  double matrix_free_margin_ = 0.0;
  PetscBool user_solver_ = PETSC_FALSE; // -visc_ksp_type or -visc_pc_type given
  std::function<PetscErrorCode()> refresh_ghosts_;
  ViscousJacobiSystem jacobi_;
  int last_sweeps_ = 0; // of the last matrix-free solve (0: none yet; the first one counts as 1)
  std::vector<double> sweep_out_, guess_;
};

// Adds to `force` (3 per local particle, ghosts included) the viscous force the fluid exerts on each
// wall particle in the last predictor, from velocity_star: the reaction of the wall terms of eq. (8),
// so that it balances the fluid's momentum exactly [N; N/m in 2D]. Zero with free slip.
void viscousWallForces(const IsphContext &ctx, double *force);

// Assembles the rows of eq. (8), V_i-scaled, into `rows` and the right-hand sides (3 per row). The
// no-slip wall term acts on the tangential velocity only, dt a beta (I - n n)(v_i - v_w): per wall pair
// W = dt a beta (I - n n), component d's matrix takes the diagonal D_d = W_dd + sum_{e != d} |W_de| and
// the rest (D - W) v goes to the right-hand side with the lagged velocity (velocity_star: v^n or the
// last Picard iterate). D - W is diagonally dominant, hence positive semi-definite, so the step stays
// unconditionally stable without an undamped mode (lagging the cross terms alone gave the corner
// particles of a granular column an amplification near -1); for walls along the axes W is diagonal and
// D = W: exact, nothing lagged. `rows` carries component 0's diagonal (a symmetric M-matrix, as is every
// component's); `diagonal_shift` (dim per row, may be null) gets V (D_d - D_0): component d's operator
// is the matrix plus that diagonal.
void assembleViscousRows(const IsphContext &ctx, double dt, RowBuffer *rows, std::vector<double> *rhs,
                         std::vector<double> *diagonal_shift = nullptr);

} // namespace granular_isph
