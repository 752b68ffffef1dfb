#pragma once
// Preconditioned CG (Jacobi or SSOR) for a few right-hand sides with the same symmetric matrix, solved
// together: one pass over the matrix per iteration serves every column (PETSc's MAIJ product on interleaved
// vectors), where one KSPSolve per column would pass it once per column and iteration.

#include <petscmat.h>

#include <vector>

namespace granular_isph {

struct BlockCgResult {
  std::vector<PetscInt> iterations; // per column: the iterations until its own test was met
  std::vector<PetscReal> residual;  // per column: the final |b - A x| of the recurrence
  std::vector<PetscReal> rhs_norm;  // per column: |b|
  bool converged = false;           // every column met its test within max_it
  bool breakdown = false;           // p^T A p <= 0 or not finite: A is not positive definite
};

// Solves A x_c = b_c (c < b.size() <= 3), x holding the initial guesses. Each column runs its own CG
// recurrence (its own alpha and beta: the same iterates as one CG per column) and stops when
// |b_c - A x_c| <= max(rtol |b_c|, atol[c]), the test of PETSc's KSPConvergedDefault with the
// unpreconditioned norm. Stops without convergence after max_it iterations or at a breakdown.
// diagonal_shift (may be null, else one vector a column, A's row layout): column c solves
// (A + diag(s_c)) x_c = b_c, each with the Jacobi preconditioner of its own diagonal; the product stays
// one pass over A for all columns (the viscous components, whose wall terms differ on the diagonal only).
PetscErrorCode blockJacobiCg(Mat A, const std::vector<Vec> &b, const std::vector<Vec> &x, PetscReal rtol,
                             const std::vector<PetscReal> &atol, PetscInt max_it, BlockCgResult *result,
                             const std::vector<Vec> *diagonal_shift = nullptr);

// The same solve and test with the SSOR preconditioner (relaxation factor omega in (0, 2); 1: symmetric
// Gauss-Seidel) of the whole matrix in one order of all ranks' rows (the ranks coloured so that coupled
// ranks differ: rank_colouring.hpp), applied by Eisenstat's trick so that an iteration costs about one
// pass over A like Jacobi's but takes about 0.5 of its iterations (src/block_ssor_cg.cpp). On one rank
// the order is the natural one. A must be an AIJ matrix, symmetric with a positive diagonal (of
// A + diag(s_c)); a non-positive one is reported as a breakdown. Only the lower part (in that order) and
// diagonal of A's diagonal block and its off-rank block are read: the solve is that of the symmetric
// matrix they define. The recurrence's residual
// |r_c| is that of the transformed system times the ratio last measured; the true |b_c - A x_c| of the
// recurrence (half a pass) decides every stop, as for Jacobi. The columns stop together, when the last
// one meets its test (a pass serves all of them, so going on costs nothing and one check a solve
// suffices): iterations are then the same for all. residual: the last true one, or the estimate after
// max_it. workspace (may be null): arrays kept from one solve to the next (the copy of A's lower part
// and the CG vectors, about 1.5 times A's values), so that their pages are touched once and not every step.
struct BlockSsorWorkspace {
  std::vector<PetscInt> li, lj, order, position;
  std::vector<PetscScalar> la, diagonal;
  std::vector<PetscReal> d, inv_d, sqrt_d, t, z, off, rhat, p, q, dx;
};
PetscErrorCode blockSsorCg(Mat A, const std::vector<Vec> &b, const std::vector<Vec> &x, PetscReal rtol,
                           const std::vector<PetscReal> &atol, PetscInt max_it, BlockCgResult *result,
                           const std::vector<Vec> *diagonal_shift = nullptr,
                           BlockSsorWorkspace *workspace = nullptr, PetscReal omega = 1.0);

// The relaxation factor for a matrix whose rows are diagonally dominant by at least `margin`
// (dominanceMargin): 1 + 0.6 (1 - sqrt(margin)), a fit to the best of omega = 1.0-1.6 on the sloshing
// tank's viscous matrix at margins 0.79, 0.27 and 0.068 (best 1.0, 1.3 and 1.4-1.5; docs/theory.md 9.1).
PetscReal ssorRelaxation(PetscReal margin);

} // namespace granular_isph
