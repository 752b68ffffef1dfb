// The matrix-free Jacobi solve of the viscous predictor (viscous_jacobi.hpp) on 1 and 2 ranks: its
// sweep is the assembled system's (the residual b - A x and the margin equal those of the matrix of
// assembleViscousRows), and a water-like channel solved with it follows the matrix path's run to the
// solvers' tolerance.
#include "granular_isph/simulation.hpp"
#include "granular_isph/viscous_jacobi.hpp"
#include "granular_isph/viscous_solver.hpp"
#include "test_channel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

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
  double r_fused[3] = {0, 0, 0}, b_fused[3] = {0, 0, 0}, r_plain[3] = {0, 0, 0}, b_plain[3] = {0, 0, 0};
  buildViscousJacobiSystem(ctx, c.dt, x.data(), &system, fused.data(), r_fused, b_fused);
  viscousJacobiSweep(ctx, system, x.data(), plain.data(), r_plain, b_plain);
  double worst_iterate = 0.0;
  for (std::size_t q = 0; q < fused.size(); ++q)
    worst_iterate = std::max(worst_iterate, std::fabs(fused[q] - plain[q]));
  EXPECT_LE(worst_iterate, 1e-14);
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
    double sums[4] = {r_fused[d], b_fused[d], r_plain[d], b_plain[d]};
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
  double local_margin = system.min_margin, global_margin = 0.0, assembled_margin = 0.0;
  MPI_Allreduce(&local_margin, &global_margin, 1, MPI_DOUBLE, MPI_MIN, PETSC_COMM_WORLD);
  MPI_Allreduce(&margin, &assembled_margin, 1, MPI_DOUBLE, MPI_MIN, PETSC_COMM_WORLD);
  EXPECT_NEAR(global_margin, assembled_margin, 1e-12);
  for (Vec *v : {&xv, &bv, &rv}) ASSERT_EQ(VecDestroy(v), 0);
  ASSERT_EQ(MatDestroy(&A), 0);
}

// The channel at nu dt / dx^2 = 1e-4 (margin about 0.999): from the first step on the predictor runs
// matrix-free (the Jacobi build measures the margin; no matrix is ever built), and after 5 steps the
// velocities equal those of the matrix path (-visc_matrix_free_margin 0) to the solvers' tolerance.
TEST_P(ViscousJacobi, WaterLikeChannelFollowsTheMatrixPath) {
  const int dim = GetParam();
  std::map<std::int64_t, std::array<double, 3>> velocity[2];
  double vmax = 0.0;
  for (int run = 0; run < 2; ++run) {
    Config c = wallChannel(dim, "jacobi_channel");
    c.dt = 0.01;
    c.nu = 1e-4 * c.dx * c.dx / c.dt;
    c.visc_matrix_free_margin = run == 0 ? 0.0 : 0.99;
    Simulation s(PETSC_COMM_WORLD, c);
    ASSERT_EQ(s.setUp(), 0);
    for (int step = 1; step <= 5; ++step) {
      ASSERT_EQ(s.step(), 0);
      EXPECT_EQ(s.lastViscousReport().matrix_free, run == 1) << "step " << step;
      EXPECT_EQ(s.viscousSolver().matrix() == nullptr, run == 1) << "step " << step;
      if (run == 1) {
        // every sweep is one iteration of each component; one sweep alone would not be checked
        EXPECT_GE(s.lastViscousReport().iterations, 2 * dim);
        EXPECT_LE(s.lastViscousReport().iterations, 4 * dim);
      }
    }
    const std::int64_t *id = s.store().integer(s.fields().id), *kind = s.store().integer(s.fields().kind);
    const double *v = s.store().real(s.fields().velocity);
    for (std::size_t i = 0; i < s.store().numOwned(); ++i)
      if (kind[i] == kFluid) {
        velocity[run][id[i]] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
        vmax = std::max(vmax, std::fabs(v[3 * i]));
      }
  }
  double worst = 0.0;
  ASSERT_EQ(velocity[0].size(), velocity[1].size());
  for (const auto &[k, u] : velocity[0])
    for (int d = 0; d < 3; ++d) worst = std::max(worst, std::fabs(u[d] - velocity[1].at(k)[d]));
  MPI_Allreduce(MPI_IN_PLACE, &worst, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &vmax, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  // 5 steps of 1 m/s2: |v| ~ 0.05 m/s; the viscous solves meet rtol 1e-6 relative to |b| ~ |v|
  EXPECT_GT(vmax, 0.04);
  EXPECT_LE(worst, 1e-6 * vmax);
  int rank;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  if (rank == 0)
    std::printf(
        "measured: %dD channel, matrix-free against matrix viscous path after 5 steps: max |dv| = %.2e "
        "(max |v| %.3g m/s)\n",
        dim, worst, vmax);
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
