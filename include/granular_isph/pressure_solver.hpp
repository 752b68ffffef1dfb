#pragma once
// The pressure Poisson equation and the projection (eq. 5):
//   (1/rho0) lap p_i = div(v*)_i / dt + alpha (rho0 - rho_i) / (rho0 dt^2)       (Asai et al. 2012,
//   doi 10.1155/2012/139583: divergence-free source stabilised by a relaxed density-invariance term)
// with the Morris Laplacian, the corrected divergence, and
//  - free surface: Dirichlet p = 0 on flagged particles (their rows are identities, their columns drop
//    out of the other rows, so the matrix stays symmetric);
//  - walls: a hydrostatic-consistent Neumann condition through the wall particles: in the sums of
//    fluid particle i, wall particle w carries p_w = p_i + rho0 g . (x_w - x_i), so a wall pair adds
//    only a known term c_iw rho0 g . (x_w - x_i) to the right-hand side. A fluid at rest in a tank is
//    then an exact discrete solution.
// Rows are scaled by V_i: the matrix is symmetric positive (semi-)definite. Without any free-surface
// particle the constant is its null space, attached to the matrix. KSP prefix ppe_ (default CG +
// BoomerAMG, warm start from the previous pressure).
//
// Correction: v^{n+1} = v* - (dt / rho0) grad p, with the corrected difference gradient (exact for
// the linear hydrostatic field) and the same wall pressures.
#include "granular_isph/isph_context.hpp"
#include "granular_isph/linear_system.hpp"

namespace granular_isph {

class PressureSolver {
public:
  PetscErrorCode setUp(MPI_Comm comm);
  // Solves for the pressure of the owned fluid particles. `surface_total` is the global number of
  // free-surface particles (0: pure Neumann, constant null space).
  PetscErrorCode solve(const IsphContext &ctx, double dt, PetscInt nlocal_rows, std::int64_t surface_total,
                       SolveReport *report);
  Mat matrix() const { return A_; }
  ~PressureSolver();

private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  LinearSolver solver_;
  Mat A_ = nullptr;
};

// Assembles the V_i-scaled PPE rows and their right-hand sides.
void assemblePressureRows(const IsphContext &ctx, double dt, RowBuffer *rows, std::vector<double> *rhs);

// v^{n+1} = v* - dt/rho0 grad p for the owned fluid particles (pressure gathered to the ghosts).
void correctVelocity(const IsphContext &ctx, double dt);

// Wall and structure particles receive the Shepard interpolation of the fluid pressure plus the
// hydrostatic difference (Adami et al. 2012, doi 10.1016/j.jcp.2012.05.005): for output and forces.
void interpolateWallPressure(const IsphContext &ctx);

} // namespace granular_isph
