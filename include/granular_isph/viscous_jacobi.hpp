#pragma once
// The viscous predictor's system (eq. 8, the rows of assembleViscousRows) solved without a matrix, by
// Jacobi sweeps over the pair list, for systems so strongly diagonally dominant that every sweep takes
// two or more digits off the error: water at an advective time step has nu dt / dx^2 ~ 1e-5 and a
// dominance margin of 0.9999, where building, handing over and preconditioning a matrix cost a tenth of
// the step for a solve of one or two iterations (docs/performance.md, session 27). With the margin
// m = min_i (a_ii - sum_j |a_ij|) / a_ii the Jacobi iteration matrix J = D^-1 (D - A) has
// |J|_inf <= 1 - m, so the error and the scaled residual D^-1 (b - A x) shrink by at least 1 - m a
// sweep in the max norm (docs/theory.md 9.1).
#include "granular_isph/isph_context.hpp"

#include <vector>

namespace granular_isph {

struct ViscousJacobiSystem {
  std::vector<double> coefficient; // per pair: -a_ij >= 0 of a fluid row's fluid neighbour, else 0;
                                   // empty when the build was told not to keep them
  std::vector<double> diagonal;    // 3 per row: component d's a_ii
  std::vector<double> rhs;         // 3 per row
  double min_margin = 1.0;         // of this rank's rows, over the components
  double off_squared = 0.0;        // sum over this rank's rows of off_i^2, off_i = sum_j |a_ij|
  double off_max = 0.0;            // the largest off_i of this rank's rows
};

// What a sweep from x to x' measures over this rank's rows, component by component: |b - A x|^2 (exact),
// |b|^2, and of the change c = x' - x, max_i |c_i| and sum_i c_i^2. They bound the residual of the
// iterate the sweep returns: row by row b - A x' = (A - D)(x - x') = -(A - D) c, so over all ranks
//   |b - A x'| <= max |c| sqrt(sum off_i^2)   (|((A - D) c)_i| <= off_i max |c|), and
//   |b - A x'| <= max off_i |c|               (|A - D|_2 <= |A - D|_inf = max off_i: A - D is symmetric,
//                                              a_ij = a_ji for a constant viscosity, the path's condition).
struct JacobiSweepNorms {
  double residual2[3] = {0, 0, 0};
  double rhs2[3] = {0, 0, 0};
  double change_max[3] = {0, 0, 0};
  double change2[3] = {0, 0, 0};
};

// The rows of eq. (8) for the owned fluid particles (ctx.fluid), component by component, and in the
// same pass the first sweep from x0 (as viscousJacobiSweep). keep_coefficients: whether to keep the
// coefficients a further viscousJacobiSweep reads (one write per pair; a solve that stops after this
// sweep does not need them).
void buildViscousJacobiSystem(const IsphContext &ctx, double dt, const double *x0, bool keep_coefficients,
                              ViscousJacobiSystem *system, double *out, JacobiSweepNorms *norms);

// One sweep: out (3 per row) = D^-1 (b - (A - D) x), x: 3 per local particle (ghosts: their owners'
// values). Adds this rank's rows to norms (which the caller zeroes).
void viscousJacobiSweep(const IsphContext &ctx, const ViscousJacobiSystem &system, const double *x,
                        double *out, JacobiSweepNorms *norms);

} // namespace granular_isph
