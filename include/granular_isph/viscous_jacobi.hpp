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
  std::vector<double> coefficient; // per pair: -a_ij >= 0 of a fluid row's fluid neighbour, else 0
  std::vector<double> diagonal;    // 3 per row: component d's a_ii
  std::vector<double> rhs;         // 3 per row
  double min_margin = 1.0;         // of this rank's rows, over the components
};

// The rows of eq. (8) for the owned fluid particles (ctx.fluid), component by component, and in the
// same pass the first sweep from x0 (as viscousJacobiSweep).
void buildViscousJacobiSystem(const IsphContext &ctx, double dt, const double *x0,
                              ViscousJacobiSystem *system, double *out, double residual2[3], double rhs2[3]);

// One sweep: out (3 per row) = D^-1 (b - (A - D) x), x: 3 per local particle (ghosts: their owners'
// values). Adds the squares of b - A x to residual2[d] and those of b to rhs2[d], component by
// component, over this rank's rows.
void viscousJacobiSweep(const IsphContext &ctx, const ViscousJacobiSystem &system, const double *x,
                        double *out, double residual2[3], double rhs2[3]);

} // namespace granular_isph
