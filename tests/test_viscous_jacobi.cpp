// The matrix-free Jacobi solve of the viscous predictor (viscous_jacobi.hpp) on 1 and 2 ranks: its
// sweep is the assembled system's (the residual b - A x and the margin equal those of the matrix of
// assembleViscousRows), and a water-like channel solved with it follows the matrix path's run to the
// solvers' tolerance.
#include "granular_isph/errors.hpp"
#include "granular_isph/simulation.hpp"
#include "granular_isph/viscous_jacobi.hpp"
#include "granular_isph/viscous_solver.hpp"
#include "test_channel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

using namespace granular_isph;

namespace {
class ViscousJacobi : public ::testing::TestWithParam<int> {};

// the smallest (a_ii - sum_j |a_ij|) / a_ii over the local rows of A
double dominanceMargin(Mat A) {
  PetscInt rstart, rend;
  MatGetOwnershipRange(A, &rstart, &rend);
  double worst = 1e300;
  for (PetscInt r = rstart; r < rend; ++r) {
    PetscInt n;
    const PetscInt *cols;
    const PetscScalar *vals;
    MatGetRow(A, r, &n, &cols, &vals);
    double diag = 0, off = 0;
    for (PetscInt k = 0; k < n; ++k)
      (cols[k] == r ? diag : off) += cols[k] == r ? vals[k] : std::fabs(vals[k]);
    worst = std::min(worst, (diag - off) / diag);
    MatRestoreRow(A, r, &n, &cols, &vals);
  }
  return worst;
}
} // namespace

// For a velocity field that is a function of the particles' ids (so ghosts carry their owners' values),
// the fused first sweep and a plain sweep give the same iterate, and their residual per component is
// |b - (A + diag(s_d)) x| of the assembled matrix; the margin is the smallest of the components'.
TEST_P(ViscousJacobi, SweepIsTheAssembledSystem) {
  const int dim = GetParam();
  Config c = wallChannel(dim, "jacobi_sweep");
  c.nu = 0.1;
  c.dt = 0.01;
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  IsphContext ctx;
  PetscInt nlocal = 0;
  ASSERT_EQ(s.isphContext(&ctx, &nlocal), 0);
  ctx.old_pressure_gradient.assign(3 * ctx.fluid.size(), 0.0);
  const std::int64_t *id = s.store().integer(s.fields().id);
  std::vector<double> x(3 * s.store().numLocal());
  for (std::size_t i = 0; i < s.store().numLocal(); ++i)
    for (int d = 0; d < 3; ++d)
      x[3 * i + d] = d < dim ? std::sin(0.37 * static_cast<double>(id[i]) + d) : 0.0;
  RowBuffer rows;
  std::vector<double> rhs, shift;
  assembleViscousRows(ctx, c.dt, &rows, &rhs, &shift);
  Mat A;
  ASSERT_EQ(assembleMatrix(PETSC_COMM_WORLD, &rows, &A), 0);
  ViscousJacobiSystem system;
  std::vector<double> fused(3 * ctx.fluid.size()), plain(3 * ctx.fluid.size());
  JacobiSweepNorms n_fused, n_plain;
  buildViscousJacobiSystem(ctx, c.dt, x.data(), true, &system, fused.data(), &n_fused);
  viscousJacobiSweep(ctx, system, x.data(), plain.data(), &n_plain);
  // the same sums in the same order: the same bits (a step may take either, by the coefficients rule)
  EXPECT_EQ(fused, plain);
  // a build that keeps no coefficients makes the same sweep, bit for bit
  {
    ViscousJacobiSystem lean;
    JacobiSweepNorms n_lean;
    std::vector<double> out(3 * ctx.fluid.size());
    buildViscousJacobiSystem(ctx, c.dt, x.data(), false, &lean, out.data(), &n_lean);
    EXPECT_TRUE(lean.coefficient.empty());
    EXPECT_EQ(out, fused);
    EXPECT_EQ(lean.diagonal, system.diagonal);
    EXPECT_EQ(lean.off_squared, system.off_squared);
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(n_lean.residual2[d], n_fused.residual2[d]);
      EXPECT_EQ(n_lean.change2[d], n_fused.change2[d]);
    }
  }
  Vec xv, bv, rv;
  ASSERT_EQ(MatCreateVecs(A, &xv, &bv), 0);
  ASSERT_EQ(VecDuplicate(xv, &rv), 0);
  double margin = 1e300;
  for (int d = 0; d < dim; ++d) {
    Mat Ad;
    ASSERT_EQ(MatDuplicate(A, MAT_COPY_VALUES, &Ad), 0);
    PetscScalar *xx, *bb, *rr;
    ASSERT_EQ(VecGetArray(xv, &xx), 0);
    ASSERT_EQ(VecGetArray(bv, &bb), 0);
    ASSERT_EQ(VecGetArray(rv, &rr), 0);
    for (PetscInt k = 0; k < nlocal; ++k) {
      xx[k] = x[3 * ctx.fluid[k] + d];
      bb[k] = rhs[3 * k + d];
      rr[k] = shift[dim * k + d];
    }
    ASSERT_EQ(VecRestoreArray(xv, &xx), 0);
    ASSERT_EQ(VecRestoreArray(bv, &bb), 0);
    ASSERT_EQ(VecRestoreArray(rv, &rr), 0);
    ASSERT_EQ(MatDiagonalSet(Ad, rv, ADD_VALUES), 0);
    margin = std::min(margin, dominanceMargin(Ad));
    ASSERT_EQ(MatMult(Ad, xv, rv), 0);
    ASSERT_EQ(VecAYPX(rv, -1.0, bv), 0);
    PetscReal r_norm, b_norm;
    ASSERT_EQ(VecNorm(rv, NORM_2, &r_norm), 0);
    ASSERT_EQ(VecNorm(bv, NORM_2, &b_norm), 0);
    double sums[4] = {n_fused.residual2[d], n_fused.rhs2[d], n_plain.residual2[d], n_plain.rhs2[d]};
    MPI_Allreduce(MPI_IN_PLACE, sums, 4, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    // (b is 0 for the components gravity does not act on: the scale is |b| + |r|)
    const double scale = b_norm + r_norm;
    EXPECT_NEAR(std::sqrt(sums[0]), r_norm, 1e-12 * scale) << "component " << d;
    EXPECT_NEAR(std::sqrt(sums[2]), r_norm, 1e-12 * scale) << "component " << d;
    EXPECT_NEAR(std::sqrt(sums[1]), b_norm, 1e-12 * scale) << "component " << d;
    EXPECT_GT(r_norm, 1e-3 * b_norm) << "x is not the solution: the comparison would be empty";
    EXPECT_GT(r_norm, 0.0);
    ASSERT_EQ(MatDestroy(&Ad), 0);
  }
  // The bound on the residual of the iterate the sweep returns (JacobiSweepNorms): a sweep from that
  // iterate (its ghosts from their owners) measures the residual, which must not exceed the bound; the
  // bound must also be close enough to be of use.
  double *vs = s.store().real(s.fields().velocity_star);
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k)
    for (int d = 0; d < 3; ++d) vs[3 * ctx.fluid[k] + d] = fused[3 * k + d];
  ASSERT_EQ(s.halo().gatherReal(&s.store(), s.fields().velocity_star), 0);
  JacobiSweepNorms n_next;
  std::vector<double> next(3 * ctx.fluid.size());
  viscousJacobiSweep(ctx, system, vs, next.data(), &n_next);
  double off_squared = system.off_squared, off_max = system.off_max;
  MPI_Allreduce(MPI_IN_PLACE, &off_squared, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &off_max, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, n_next.residual2, 3, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, n_fused.change2, 3, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, n_fused.change_max, 3, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  for (int d = 0; d < dim; ++d) {
    const double residual = std::sqrt(n_next.residual2[d]);
    const double by_max_change = n_fused.change_max[d] * std::sqrt(off_squared);
    const double by_norm = off_max * std::sqrt(n_fused.change2[d]);
    EXPECT_LE(residual, by_max_change) << "component " << d;
    EXPECT_LE(residual, by_norm) << "component " << d;
    EXPECT_GE(residual, 0.05 * std::min(by_max_change, by_norm)) << "component " << d;
    std::printf(
        "component %d: residual of the returned iterate %.3e, bounds %.3e (max change), %.3e (norm)\n", d,
        residual, by_max_change, by_norm);
  }
  double local_margin = system.min_margin, global_margin = 0.0, assembled_margin = 0.0;
  MPI_Allreduce(&local_margin, &global_margin, 1, MPI_DOUBLE, MPI_MIN, PETSC_COMM_WORLD);
  MPI_Allreduce(&margin, &assembled_margin, 1, MPI_DOUBLE, MPI_MIN, PETSC_COMM_WORLD);
  EXPECT_NEAR(global_margin, assembled_margin, 1e-12);
  for (Vec *v : {&xv, &bv, &rv}) ASSERT_EQ(VecDestroy(v), 0);
  ASSERT_EQ(MatDestroy(&A), 0);
}

// The channel at nu dt / dx^2 = 1e-4 (margin about 0.999): from the first step on the predictor runs
// matrix-free (the Jacobi build measures the margin; no matrix is ever built), and its velocities equal
// those of the matrix path (-visc_matrix_free_margin 0) to the solvers' tolerance. Both paths stop at
// |b - A x| <= rtol |b| (|b| ~ |v|, 2-norms over the fluid), so a step's velocities may differ by up to
// about rtol |v| in the 2-norm, and by as much at a single particle: over n steps n rtol |v|, with rtol
// the larger of the two systems' (the pressure solve's 1e-8 carries the difference on). Run at the
// Newtonian default (1e-6), the sweep stops by the bound on its result's residual from step 2 on, and
// the velocity is disturbed before step 6 (both runs alike) so that a step after a one-sweep step needs
// another sweep and builds the rows again for it; run at 1e-10 the steps need 2-3 sweeps, so the rows'
// coefficients are kept from the third sweep of step 1 or from a step after a two-sweep step, and
// read by later sweeps. Each path is
// asserted taken.
TEST_P(ViscousJacobi, WaterLikeChannelFollowsTheMatrixPath) {
  const int dim = GetParam();
  const int steps = 7;
  for (const double rtol : {1e-6, 1e-10}) {
    char value[32];
    std::snprintf(value, sizeof value, "%g", rtol);
    ASSERT_EQ(PetscOptionsSetValue(nullptr, "-visc_ksp_rtol", value), 0);
    std::map<std::int64_t, std::array<double, 3>> velocity[2];
    double vmax = 0.0, vnorm2 = 0.0;
    int rebuilt = 0, read_kept = 0, most_sweeps = 0;
    for (int run = 0; run < 2; ++run) {
      Config c = wallChannel(dim, "jacobi_channel");
      c.dt = 0.01;
      c.nu = 1e-4 * c.dx * c.dx / c.dt;
      c.visc_matrix_free_margin = run == 0 ? 0.0 : 0.99;
      Simulation s(PETSC_COMM_WORLD, c);
      ASSERT_EQ(s.setUp(), 0);
      int last_sweeps = 0;
      for (int step = 1; step <= steps; ++step) {
        if (step == 6) {
          const std::int64_t *id = s.store().integer(s.fields().id),
                             *kind = s.store().integer(s.fields().kind);
          double *v = s.store().real(s.fields().velocity);
          for (std::size_t i = 0; i < s.store().numOwned(); ++i)
            if (kind[i] == kFluid) v[3 * i] += 0.01 * std::sin(0.37 * static_cast<double>(id[i]));
        }
        ASSERT_EQ(s.step(), 0);
        EXPECT_EQ(s.lastViscousReport().matrix_free, run == 1) << "step " << step;
        EXPECT_EQ(s.viscousSolver().matrix() == nullptr, run == 1) << "step " << step;
        if (run == 1) {
          // every sweep is one iteration of each component
          const int sweeps = static_cast<int>(s.lastViscousReport().iterations) / dim;
          EXPECT_GE(sweeps, 1);
          EXPECT_LE(sweeps, 5);
          const int builds = s.lastViscousReport().row_builds;
          // the rule (viscous_solver.cpp): the coefficients are kept from a step's third sweep on, and
          // from its first when the last step needed two or more (the first step counting as one)
          EXPECT_EQ(builds, last_sweeps >= 2 ? 1 : std::min(sweeps, 3)) << "step " << step;
          if (builds > 1) ++rebuilt;
          if (sweeps > builds) ++read_kept;
          most_sweeps = std::max(most_sweeps, sweeps);
          last_sweeps = step == 1 ? 1 : sweeps;
        }
      }
      const std::int64_t *id = s.store().integer(s.fields().id), *kind = s.store().integer(s.fields().kind);
      const double *v = s.store().real(s.fields().velocity);
      for (std::size_t i = 0; i < s.store().numOwned(); ++i)
        if (kind[i] == kFluid) {
          velocity[run][id[i]] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
          vmax = std::max(vmax, std::fabs(v[3 * i]));
          if (run == 0)
            vnorm2 += v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2];
        }
    }
    ASSERT_EQ(PetscOptionsClearValue(nullptr, "-visc_ksp_rtol"), 0);
    EXPECT_GE(rebuilt, 1) << "no step built its rows again";
    if (rtol < 1e-8) {
      EXPECT_GE(read_kept, 1) << "no sweep read kept coefficients";
    }
    double worst = 0.0;
    ASSERT_EQ(velocity[0].size(), velocity[1].size());
    for (const auto &[k, u] : velocity[0])
      for (int d = 0; d < 3; ++d) worst = std::max(worst, std::fabs(u[d] - velocity[1].at(k)[d]));
    MPI_Allreduce(MPI_IN_PLACE, &worst, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &vmax, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &vnorm2, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    // 7 steps of 1 m/s2: |v| ~ 0.07 m/s
    EXPECT_GT(vmax, 0.06);
    const double bound = steps * std::max(rtol, 1e-8) * std::sqrt(vnorm2);
    EXPECT_LE(worst, bound);
    int rank;
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    if (rank == 0)
      std::printf(
          "measured: %dD channel, visc rtol %g, matrix-free against matrix viscous path after %d steps: "
          "max |dv| = %.2e (bound n rtol |v|_2 = %.2e; max |v| %.3g m/s; at most %d sweeps a step)\n",
          dim, rtol, steps, worst, bound, vmax, most_sweeps);
  }
}

// A non-finite velocity (one particle's) stops the matrix-free solve at its first sweep with a failed
// step, on every rank, naming the system (the start's residual and the change to the returned iterate
// are both checked; the step's retries start again from the same state and fail alike).
TEST_P(ViscousJacobi, NonFiniteVelocityFailsTheStep) {
  const int dim = GetParam();
  installErrorHandler(); // the program's: a failed step returns its code instead of aborting
  Config c = wallChannel(dim, "jacobi_nan");
  c.dt = 0.01;
  c.nu = 1e-4 * c.dx * c.dx / c.dt;
  c.dt_retries = 1;
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  ASSERT_EQ(s.step(), 0);
  EXPECT_TRUE(s.lastViscousReport().matrix_free);
  const std::int64_t *kind = s.store().integer(s.fields().kind);
  double *v = s.store().real(s.fields().velocity);
  for (std::size_t i = 0; i < s.store().numOwned(); ++i)
    if (kind[i] == kFluid) {
      v[3 * i] = std::nan("");
      break;
    }
  EXPECT_EQ(s.step(), kSolveFailed);
  EXPECT_NE(std::string(lastInputErrorMessage()).find("matrix-free Jacobi sweep"), std::string::npos)
      << lastInputErrorMessage();
  PetscPopErrorHandler();
}

// The channel at nu dt / dx^2 = 1 (margin far below the rule): the first step's Jacobi build measures
// the margin, finds it below 0.99 and hands the step to the matrix path, which every step then takes;
// the velocities are those of -visc_matrix_free_margin 0 bit for bit (the attempt leaves nothing
// behind).
TEST_P(ViscousJacobi, ViscousChannelFallsBackToTheMatrixAtTheFirstStep) {
  const int dim = GetParam();
  std::map<std::int64_t, std::array<double, 3>> velocity[2];
  for (int run = 0; run < 2; ++run) {
    Config c = wallChannel(dim, "jacobi_fallback");
    c.dt = 0.01;
    c.nu = c.dx * c.dx / c.dt;
    c.visc_matrix_free_margin = run == 0 ? 0.0 : 0.99;
    Simulation s(PETSC_COMM_WORLD, c);
    ASSERT_EQ(s.setUp(), 0);
    for (int step = 1; step <= 3; ++step) {
      ASSERT_EQ(s.step(), 0);
      EXPECT_FALSE(s.lastViscousReport().matrix_free) << "step " << step;
      EXPECT_NE(s.viscousSolver().matrix(), nullptr) << "step " << step;
    }
    const std::int64_t *id = s.store().integer(s.fields().id), *kind = s.store().integer(s.fields().kind);
    const double *v = s.store().real(s.fields().velocity);
    for (std::size_t i = 0; i < s.store().numOwned(); ++i)
      if (kind[i] == kFluid) velocity[run][id[i]] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
  }
  EXPECT_EQ(velocity[0], velocity[1]);
}

INSTANTIATE_TEST_SUITE_P(Dimensions, ViscousJacobi, ::testing::Values(2, 3));
