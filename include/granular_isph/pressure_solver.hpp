#pragma once
// The pressure Poisson equation and the projection (eq. 5). The predictor carries -grad p^n (see
// viscous_solver.hpp); it is taken out again before the projection, v^ = v* + dt grad p^n / rho0, and
// the full pressure is solved from v^ at the current positions (not an increment: an increment carried
// by moving particles keeps p^n at a displaced particle, and the gradient of that stale value pushes
// the particle further, which made a fluid sliding over a wall unstable):
//   (1/rho0) lap p_i = div(v^)_i / dt + alpha (rho0 - rho_i) / (rho0 dt^2)      (Asai et al. 2012,
//   doi 10.1155/2012/139583: divergence-free source stabilised by a relaxed density-invariance term;
//   the second term only where no free-surface particle lies within the support, since there the
//   summation density is low from the truncated support, not from expansion)
// with the corrected divergence, the Laplacian
//   (lap p)_i = sum_j c^_ij (p_j - p_i),  c^_ij = c_ij - V b_i . (L_i grad_i W_ij),  b_i = sum_j c_ij (x_j -
//   x_i)
// (c_ij the Morris weight; the b_i term removes the first-order error of a truncated support, so the
// Laplacian of a linear field is zero also next to the free surface, where the plain Morris form gives
// a spurious source; -ppe_laplacian morris drops it), and
//  - free surface: Dirichlet condition on flagged particles (their rows are identities, their columns
//    drop out of the other rows, so the matrix stays symmetric). The value is the hydrostatic pressure
//    half a particle spacing below the surface, p_s = max(0, -rho0 g . n) dx / 2 with the outward normal
//    n = -grad C / |grad C|: a particle's centre lies dx/2 inside the fluid, so p = 0 there would put the
//    surface dx/2 too low (an error dx / (2 H) in every pressure of a column of depth H);
//  - walls: a hydrostatic-consistent Neumann condition through the wall particles: in the sums of
//    fluid particle i, wall particle w carries p_w = p_i + rho0 g . (x_w - x_i), so a wall pair adds
//    only a known term c^_iw rho0 g . (x_w - x_i) to the right-hand side. Consistently the wall's
//    v^ = v_wall + dt g (what that pressure projects back onto v_wall). A fluid at rest in a tank is
//    then an exact discrete solution.
// Rows are scaled by V_i. With the Morris Laplacian the matrix is symmetric positive (semi-)definite
// (default KSP CG); the consistent one is symmetric only where supports are full (default GMRES).
// Without any free-surface particle the constant is its null space, attached to the matrix. KSP
// prefix ppe_, preconditioner BoomerAMG, warm start from the previous pressure.
//
// Correction: v^{n+1} = v^ - (dt / rho0) grad p^{n+1}, with the corrected difference gradient (exact
// for linear fields, so for the hydrostatic one) and the same wall pressures.
#include "granular_isph/isph_context.hpp"
#include "granular_isph/linear_system.hpp"
#include "granular_isph/operators.hpp"
#include "granular_isph/shifting.hpp"

namespace granular_isph {

class PressureSolver {
public:
  PetscErrorCode setUp(MPI_Comm comm, PpeLaplacian laplacian);
  // Solves for the pressure of the owned fluid particles from velocity_star (= v^). `surface_total`
  // is the global number of free-surface particles (0: pure Neumann, constant null space).
  PetscErrorCode solve(const IsphContext &ctx, double dt, PetscInt nlocal_rows, std::int64_t surface_total,
                       SolveReport *report);
  Mat matrix() const { return A_; }
  LinearSolver &linearSolver() { return solver_; }
  ~PressureSolver();

private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  LinearSolver solver_;
  Mat A_ = nullptr;
  RowBuffer rows_; // its arrays go to the matrix; the sort buffers are kept
  PetscBool user_ksp_type_ = PETSC_FALSE;
};

// Assembles the V_i-scaled PPE rows and their right-hand sides.
void assemblePressureRows(const IsphContext &ctx, double dt, bool consistent, RowBuffer *rows,
                          std::vector<double> *rhs);

// Dirichlet values of the owned free-surface particles (before the solve; gather them to the ghosts).
void setSurfacePressure(const IsphContext &ctx);

// Corrected gradient of a pressure field at owned particle i; wall pairs carry the hydrostatic
// difference rho0 g . (x_w - x_i). `wall_neighbour` (optional): whether any neighbour is not fluid.
void pressureGradient(const IsphContext &ctx, std::size_t i, const double *field, double *grad,
                      bool *wall_neighbour = nullptr);

// The fluid's correction matrices into L (the identity elsewhere; `singular` counts the fluid particles
// left with it, as correctionMatrices), ctx->old_pressure_gradient = grad p^n of the fluid particles
// (pressure gathered to the ghosts; pressureGradient's values) and ctx->wall_neighbour, in one pass over
// the pairs: grad p_i = V L_i sum_j dp_ij F_ij x_ij needs L_i only once its sum is done, so the moment
// matrix's pass carries the sum (a pass of its own was 3-4 % of a step at 400k particles).
void correctionsAndOldPressureGradient(IsphContext *ctx, const OperatorContext &op, std::vector<double> *L,
                                       std::size_t *singular);

// v^ = v* + dt/rho0 grad p^n (fluid; ctx.old_pressure_gradient) and v^ = v_wall + dt g (walls).
void removeOldPressureGradient(const IsphContext &ctx, double dt);

// v^{n+1} = v^ - dt/rho0 grad p^{n+1} for the owned fluid particles (pressure gathered to the ghosts),
// and, with shift_sums, the shifting's pair sums of each fluid particle on the way (shifting.hpp).
void correctVelocity(const IsphContext &ctx, double dt, std::vector<ShiftSums> *shift_sums = nullptr);

// Non-penetration: a fluid particle closer than dx/2 to a wall face (through the wall particles'
// normals and depths) loses the part of its velocity, relative to the wall, that points into the wall.
// The PPE keeps particles off walls where it acts; this catches free-surface particles (the tip of a
// front running along a bed), whose Dirichlet pressure cannot push back. Returns the count; adds to
// impulse[3] the momentum it takes from the fluid (the impulse the walls receive, m (v.n) n summed,
// kg m/s), so that a momentum balance can tell the guard's share from the pressure's.
std::size_t enforceWallContact(const IsphContext &ctx, double *impulse);

// Wall and structure particles receive the Shepard interpolation of the fluid pressure plus the
// hydrostatic difference (Adami et al. 2012, doi 10.1016/j.jcp.2012.05.005): for output and forces.
void interpolateWallPressure(const IsphContext &ctx);

} // namespace granular_isph
