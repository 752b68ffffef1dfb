// The matrices of the ISPH step on 1 and 2 ranks: the viscous matrix of eq. (8) is a symmetric
// M-matrix (positive diagonal, non-positive off-diagonal entries, strictly diagonally dominant), and
// the PPE matrix without a free surface is symmetric with zero row sums (the constant is its null
// space). Assembly needs no malloc (exact preallocation; MAT_NEW_NONZERO_ALLOCATION_ERR is set).
#include "granular_isph/pressure_solver.hpp"
#include "granular_isph/simulation.hpp"
#include "granular_isph/viscous_solver.hpp"
#include "test_channel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

using namespace granular_isph;

namespace {
Config channel(int dim) {
  Config c = wallChannel(dim, "matrices");
  c.nu = 0.1;
  c.dt = 0.01; // nu dt / dx^2 = 10 in 2D
  return c;
}

class IsphMatrices : public ::testing::TestWithParam<int> {};
// Sign pattern and dominance of one local row block: counts wrong signs (diagonal <= 0 or an
// off-diagonal > 0) and returns the smallest (diag - sum |off|) / diag.
void mMatrixRows(Mat A, int *bad_sign, double *worst_margin) {
  PetscInt rstart, rend;
  ASSERT_EQ(MatGetOwnershipRange(A, &rstart, &rend), 0);
  *bad_sign = 0;
  *worst_margin = 1e300;
  for (PetscInt r = rstart; r < rend; ++r) {
    PetscInt n;
    const PetscInt *cols;
    const PetscScalar *vals;
    ASSERT_EQ(MatGetRow(A, r, &n, &cols, &vals), 0);
    double diag = 0, off = 0;
    for (PetscInt k = 0; k < n; ++k) {
      if (cols[k] == r) {
        diag = vals[k];
      } else {
        off += std::fabs(vals[k]);
        *bad_sign += vals[k] > 0;
      }
    }
    *bad_sign += diag <= 0;
    *worst_margin = std::min(*worst_margin, (diag - off) / diag);
    ASSERT_EQ(MatRestoreRow(A, r, &n, &cols, &vals), 0);
  }
}
} // namespace

TEST_P(IsphMatrices, ViscousMatrixIsASymmetricMMatrixAndPpeHasConstantNullSpace) {
  Simulation s(PETSC_COMM_WORLD, channel(GetParam()));
  ASSERT_EQ(s.setUp(), 0);
  ASSERT_EQ(s.step(), 0);
  for (Mat A : {s.viscousSolver().matrix(), s.pressureSolver().matrix()}) {
    ASSERT_NE(A, nullptr);
    PetscBool symmetric = PETSC_FALSE;
    ASSERT_EQ(MatIsSymmetric(A, 1e-12, &symmetric), 0);
    EXPECT_TRUE(symmetric);
    MatInfo info;
    ASSERT_EQ(MatGetInfo(A, MAT_GLOBAL_SUM, &info), 0);
    EXPECT_EQ(info.mallocs, 0.0) << "assembly needed mallocs";
  }
  // row by row: signs and dominance
  Mat visc = s.viscousSolver().matrix(), ppe = s.pressureSolver().matrix();
  int bad_sign = 0;
  double worst_margin = 0.0, worst_ppe_sum = 0.0;
  mMatrixRows(visc, &bad_sign, &worst_margin);
  PetscInt rstart, rend;
  ASSERT_EQ(MatGetOwnershipRange(ppe, &rstart, &rend), 0);
  for (PetscInt r = rstart; r < rend; ++r) {
    PetscInt n;
    const PetscInt *cols;
    const PetscScalar *vals;
    ASSERT_EQ(MatGetRow(ppe, r, &n, &cols, &vals), 0);
    double sum = 0, scale = 0;
    for (PetscInt k = 0; k < n; ++k) {
      sum += vals[k];
      scale += std::fabs(vals[k]);
    }
    worst_ppe_sum = std::max(worst_ppe_sum, std::fabs(sum) / scale);
    ASSERT_EQ(MatRestoreRow(ppe, r, &n, &cols, &vals), 0);
  }
  EXPECT_EQ(bad_sign, 0);
  EXPECT_GT(worst_margin, 0.0) << "not strictly diagonally dominant";
  EXPECT_LT(worst_ppe_sum, 1e-12);
  int rank;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  if (rank == 0)
    std::printf(
        "measured: %dD viscous matrix: smallest relative dominance margin (diag - sum|off|)/diag = %.3e; "
        "PPE largest relative row sum %.1e\n",
        GetParam(), worst_margin, worst_ppe_sum);
}

// The no-slip wall term acts on the tangential velocity only (docs/theory.md 9.1): in the channel,
// whose walls are normal to y, the y rows of the particles next to a wall lose the wall diagonal (their
// shift against the x rows is -V dt sum a beta < 0), the tangential x (and z) rows keep it, every
// component's operator A + diag(s_d) stays an M-matrix, and walls along the axes lag nothing: the
// right-hand side does not depend on the lagged velocity (velocity_star).
TEST_P(IsphMatrices, WallTermIsTangentialAndLagsNothingAtAxisWalls) {
  const int dim = GetParam();
  Config c = channel(dim);
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  IsphContext ctx;
  PetscInt nlocal = 0;
  ASSERT_EQ(s.isphContext(&ctx, &nlocal), 0);
  ctx.old_pressure_gradient.assign(3 * ctx.fluid.size(), 0.0);
  const std::int64_t *id = s.store().integer(s.fields().id);
  double *lagged = s.store().real(s.fields().velocity_star);
  RowBuffer rows;
  std::vector<double> rhs[2], shift;
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t i = 0; i < s.store().numLocal(); ++i)
      for (int d = 0; d < 3; ++d)
        lagged[3 * i + d] = std::sin(1.7 * static_cast<double>(id[i]) + d + 5.0 * pass);
    assembleViscousRows(ctx, c.dt, &rows, &rhs[pass], &shift);
  }
  double worst_rhs = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < rhs[0].size(); ++k) {
    worst_rhs = std::max(worst_rhs, std::fabs(rhs[0][k] - rhs[1][k]));
    scale = std::max(scale, std::fabs(rhs[0][k]));
  }
  EXPECT_LE(worst_rhs, 1e-14 * scale) << "the right-hand side depends on the lagged velocity";
  int wall_rows = 0, bad_shift = 0;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    bad_shift += shift[dim * k] != 0.0 || shift[dim * k + 1] > 0.0 || (dim == 3 && shift[dim * k + 2] != 0.0);
    wall_rows += shift[dim * k + 1] < 0.0;
  }
  EXPECT_EQ(bad_shift, 0);
  int total_wall_rows = wall_rows;
  MPI_Allreduce(MPI_IN_PLACE, &total_wall_rows, 1, MPI_INT, MPI_SUM, PETSC_COMM_WORLD);
  // the two layers of particles within the support of each wall (the third, 3 dx from the first wall
  // row, sits on the support's edge): 2 x 2 x 30 in 2D, 2 x 2 x 15 x 10 in 3D
  EXPECT_EQ(total_wall_rows, dim == 2 ? 120 : 600);
  Mat A;
  ASSERT_EQ(assembleMatrix(PETSC_COMM_WORLD, &rows, &A), 0);
  for (int d = 0; d < dim; ++d) {
    Mat Ad;
    Vec diagonal;
    ASSERT_EQ(MatDuplicate(A, MAT_COPY_VALUES, &Ad), 0);
    ASSERT_EQ(MatCreateVecs(A, &diagonal, nullptr), 0);
    ASSERT_EQ(MatGetDiagonal(A, diagonal), 0);
    PetscScalar *dd;
    ASSERT_EQ(VecGetArray(diagonal, &dd), 0);
    for (PetscInt k = 0; k < nlocal; ++k) dd[k] += shift[dim * k + d];
    ASSERT_EQ(VecRestoreArray(diagonal, &dd), 0);
    ASSERT_EQ(MatDiagonalSet(Ad, diagonal, INSERT_VALUES), 0);
    int bad_sign = 0;
    double worst_margin = 0.0;
    mMatrixRows(Ad, &bad_sign, &worst_margin);
    EXPECT_EQ(bad_sign, 0) << "component " << d;
    EXPECT_GT(worst_margin, 0.0) << "component " << d;
    ASSERT_EQ(VecDestroy(&diagonal), 0);
    ASSERT_EQ(MatDestroy(&Ad), 0);
  }
  ASSERT_EQ(MatDestroy(&A), 0);
}

// The step's gradient of p^n, summed in the correction matrices' pass (isphContext with
// old_pressure_gradient), equals pressureGradient's to the last bit, and so do the correction
// matrices and the rows next to walls. The pressure is a function of the particle id (owners and
// ghosts agree) plus the hydrostatic part, so that the wall pairs' rule contributes.
TEST_P(IsphMatrices, OldPressureGradientInTheCorrectionPassIsPressureGradients) {
  const int dim = GetParam();
  Config c = channel(dim);
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  const std::int64_t *id = s.store().integer(s.fields().id);
  double *p = s.store().real(s.fields().pressure);
  const double *x = s.store().real(s.fields().position);
  for (std::size_t i = 0; i < s.store().numLocal(); ++i)
    p[i] = 100.0 * std::sin(0.37 * static_cast<double>(id[i])) - c.rho * c.gravity[1] * x[3 * i + 1];
  IsphContext plain, fused;
  PetscInt nlocal = 0;
  ASSERT_EQ(s.isphContext(&plain, &nlocal), 0);
  const std::vector<double> L(plain.L, plain.L + 9 * s.store().numOwned());
  ASSERT_EQ(s.isphContext(&fused, &nlocal, true), 0);
  ASSERT_EQ(fused.old_pressure_gradient.size(), 3 * fused.fluid.size());
  int differ = 0, walls = 0;
  for (std::size_t k = 0; k < fused.fluid.size(); ++k) {
    const std::size_t i = fused.fluid[k];
    double grad[3];
    bool wall = false;
    pressureGradient(fused, i, p, grad, &wall);
    for (int a = 0; a < 3; ++a) differ += grad[a] != fused.old_pressure_gradient[3 * k + a];
    for (int e = 0; e < 9; ++e)
      differ += L[9 * i + static_cast<std::size_t>(e)] != fused.L[9 * i + static_cast<std::size_t>(e)];
    differ += wall != static_cast<bool>(fused.wall_neighbour[k]);
    walls += wall;
  }
  EXPECT_EQ(differ, 0);
  EXPECT_GT(walls, 0) << "no row next to a wall: the wall rule is not exercised";
}

INSTANTIATE_TEST_SUITE_P(Dimensions, IsphMatrices, ::testing::Values(2, 3));

// Variable viscosity (six decades between neighbours, a function of the particle id so that owners
// and ghosts agree): with the harmonic or arithmetic pair mean the viscous matrix stays a symmetric
// M-matrix.
class VariableViscosityMatrix : public ::testing::TestWithParam<ViscosityMean> {};

TEST_P(VariableViscosityMatrix, StaysASymmetricMMatrix) {
  Config c = channel(2);
  c.rheo.viscosity_mean = GetParam();
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  IsphContext ctx;
  PetscInt nlocal = 0;
  ASSERT_EQ(s.isphContext(&ctx, &nlocal), 0);
  const std::int64_t *id = s.store().integer(s.fields().id);
  std::vector<double> nu(s.store().numLocal());
  for (std::size_t i = 0; i < nu.size(); ++i) {
    const double u = std::fabs(std::sin(12.9898 * static_cast<double>(id[i]) + 1.0));
    nu[i] = std::pow(10.0, -3.0 + 6.0 * u);
  }
  ctx.viscosity = nu.data();
  ctx.old_pressure_gradient.assign(3 * ctx.fluid.size(), 0.0);
  RowBuffer rows;
  std::vector<double> rhs;
  assembleViscousRows(ctx, c.dt, &rows, &rhs);
  Mat A;
  ASSERT_EQ(assembleMatrix(PETSC_COMM_WORLD, &rows, &A), 0);
  PetscBool symmetric = PETSC_FALSE;
  ASSERT_EQ(MatIsSymmetric(A, 1e-10, &symmetric), 0);
  EXPECT_TRUE(symmetric);
  int bad_sign = 0;
  double worst_margin = 0.0;
  mMatrixRows(A, &bad_sign, &worst_margin);
  ASSERT_EQ(MatDestroy(&A), 0);
  EXPECT_EQ(bad_sign, 0);
  EXPECT_GT(worst_margin, 0.0) << "not strictly diagonally dominant";
}

INSTANTIATE_TEST_SUITE_P(Means, VariableViscosityMatrix,
                         ::testing::Values(ViscosityMean::Harmonic, ViscosityMean::Arithmetic));

// The nearest-pair surrogate (nearestPairMatrix) of both matrices: its entries are a subset of A's
// plus the diagonal, its row sums equal A's (dropped entries lumped), it is symmetric like A, the
// viscous one stays an M-matrix, and on the interior lattice it keeps the nearest and next-nearest
// pairs: 9 entries a row in 2D, 19 in 3D (threshold 0.4; weights at dx, sqrt 2 dx, sqrt 3 dx, 2 dx are
// 1, 0.50, 0.26, 0.13 of the largest).
TEST_P(IsphMatrices, NearestPairMatrixKeepsRowSumsSymmetryAndTheNearestStencil) {
  Simulation s(PETSC_COMM_WORLD, channel(GetParam()));
  ASSERT_EQ(s.setUp(), 0);
  ASSERT_EQ(s.step(), 0);
  const int dim = GetParam();
  for (Mat A : {s.viscousSolver().matrix(), s.pressureSolver().matrix()}) {
    Mat P;
    ASSERT_EQ(nearestPairMatrix(A, 0.4, &P), 0);
    PetscBool symmetric = PETSC_FALSE;
    ASSERT_EQ(MatIsSymmetric(P, 1e-12, &symmetric), 0);
    EXPECT_TRUE(symmetric);
    PetscInt rstart, rend;
    ASSERT_EQ(MatGetOwnershipRange(A, &rstart, &rend), 0);
    double worst_sum = 0.0;
    int not_in_a = 0, positive_off = 0, a_positive_off = 0;
    std::map<PetscInt, int> row_lengths;
    for (PetscInt r = rstart; r < rend; ++r) {
      PetscInt na, np;
      const PetscInt *ca, *cp;
      const PetscScalar *va, *vp;
      ASSERT_EQ(MatGetRow(A, r, &na, &ca, &va), 0);
      std::map<PetscInt, double> a_row;
      double sum_a = 0, scale = 0;
      for (PetscInt k = 0; k < na; ++k) {
        a_row[ca[k]] = va[k];
        sum_a += va[k];
        scale += std::fabs(va[k]);
        a_positive_off += ca[k] != r && va[k] > 0;
      }
      ASSERT_EQ(MatRestoreRow(A, r, &na, &ca, &va), 0);
      ASSERT_EQ(MatGetRow(P, r, &np, &cp, &vp), 0);
      double sum_p = 0;
      for (PetscInt k = 0; k < np; ++k) {
        sum_p += vp[k];
        if (cp[k] != r) {
          not_in_a += a_row.count(cp[k]) == 0 || a_row[cp[k]] != vp[k];
          positive_off += vp[k] > 0;
        }
      }
      ++row_lengths[np];
      ASSERT_EQ(MatRestoreRow(P, r, &np, &cp, &vp), 0);
      worst_sum = std::max(worst_sum, std::fabs(sum_p - sum_a) / scale);
    }
    EXPECT_EQ(not_in_a, 0) << "P has an off-diagonal entry that is not A's";
    if (a_positive_off == 0) {
      EXPECT_EQ(positive_off, 0) << "P lost the M-matrix sign pattern";
    }
    EXPECT_LT(worst_sum, 1e-13) << "row sums changed";
    // the most common row length is the interior stencil
    int typical = 0, count = 0;
    for (const auto &[len, n] : row_lengths)
      if (n > count) typical = len, count = n;
    EXPECT_EQ(typical, dim == 2 ? 9 : 19);
    int rank;
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    MatInfo ia, ip;
    PetscInt rows, cols;
    ASSERT_EQ(MatGetInfo(A, MAT_GLOBAL_SUM, &ia), 0);
    ASSERT_EQ(MatGetInfo(P, MAT_GLOBAL_SUM, &ip), 0);
    ASSERT_EQ(MatGetSize(A, &rows, &cols), 0);
    if (rank == 0)
      std::printf("measured: %dD nearest-pair matrix: typical row %d entries, %.1f a row on average (A: "
                  "%.1f); largest relative row-sum change %.1e\n",
                  dim, typical, ip.nz_used / rows, ia.nz_used / rows, worst_sum);
    ASSERT_EQ(MatDestroy(&P), 0);
  }
}
