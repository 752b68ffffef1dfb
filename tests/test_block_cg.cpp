// Block CG (blockJacobiCg, blockSsorCg, LinearSolver::solveJacobiBlock): each column must follow its own
// CG recurrence, so it needs the iterations of PETSc's CG with the same preconditioner (Jacobi, or SOR:
// PETSc's default local symmetric sweep with omega 1 is the SSOR that blockSsorCg applies by
// Eisenstat's trick) for that column alone and reaches the same solution to the tolerance; a column
// whose right-hand side is a million times smaller must still be solved to its own relative tolerance;
// an indefinite operator must be reported.
#include "granular_isph/block_cg.hpp"
#include "granular_isph/linear_system.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

using namespace granular_isph;

namespace {
constexpr int kSide = 20, kPoints = kSide * kSide;

// shift * I + a variable-coefficient 5-point Laplacian (the margin of its rows grows with the shift)
PetscErrorCode shiftedLaplacian(MPI_Comm comm, double shift, Mat *A) {
  PetscFunctionBeginUser;
  int rank, size;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const PetscInt n = kPoints / size + (rank < kPoints % size ? 1 : 0);
  PetscInt rstart = 0;
  MPI_Exscan(&n, &rstart, 1, MPIU_INT, MPI_SUM, comm);
  if (rank == 0) rstart = 0;
  RowBuffer rows;
  for (PetscInt g = rstart; g < rstart + n; ++g) {
    const int ix = static_cast<int>(g % kSide), iy = static_cast<int>(g / kSide);
    const int nb[4][2] = {{ix - 1, iy}, {ix + 1, iy}, {ix, iy - 1}, {ix, iy + 1}};
    const double wx = 1.0 + 3.0 * iy / kSide;
    double diag = shift * (1.0 + 0.5 * std::sin(0.1 * g));
    for (int q = 0; q < 4; ++q)
      if (nb[q][0] >= 0 && nb[q][0] < kSide && nb[q][1] >= 0 && nb[q][1] < kSide) {
        const double w = q < 2 ? wx : 1.0;
        rows.add(nb[q][0] + kSide * nb[q][1], -w);
        diag += w;
      }
    rows.add(g, diag);
    rows.endRow();
  }
  PetscCall(assembleMatrix(comm, &rows, A));
  PetscFunctionReturn(0);
}

void fill(Vec v, double scale, double phase) {
  PetscInt rstart, rend;
  VecGetOwnershipRange(v, &rstart, &rend);
  PetscScalar *a;
  VecGetArray(v, &a);
  for (PetscInt g = rstart; g < rend; ++g) a[g - rstart] = scale * (std::cos(0.37 * g + phase) + 0.2);
  VecRestoreArray(v, &a);
}

double relativeDifference(Vec x, Vec y) {
  Vec d;
  VecDuplicate(x, &d);
  VecWAXPY(d, -1.0, x, y);
  PetscReal nd, ny;
  VecNorm(d, NORM_2, &nd);
  VecNorm(y, NORM_2, &ny);
  VecDestroy(&d);
  return nd / ny;
}
// PETSc's CG with the preconditioner (jacobi or sor) on A to the block solver's test (unpreconditioned
// norm, nonzero guess): the reference each column of the block CG must reproduce
KSP referenceCg(MPI_Comm comm, Mat A, double rtol, const std::string &pc_name) {
  KSP ksp;
  KSPCreate(comm, &ksp);
  KSPSetType(ksp, KSPCG);
  PC pc;
  KSPGetPC(ksp, &pc);
  PCSetType(pc, pc_name == "ssor" ? PCSOR : PCJACOBI);
  KSPSetOperators(ksp, A, A);
  KSPSetTolerances(ksp, rtol, 1e-50, 1e10, 1000);
  KSPSetInitialGuessNonzero(ksp, PETSC_TRUE);
  KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED);
  return ksp;
}

// The iterations column c of the block solve must take, against PETSc's CG for that column alone (its):
// Jacobi the same; SSOR stops every column with the last one (a pass serves all of them), so the
// slowest column's count, which on more than one rank is an upper bound: PETSc's SOR sweeps each rank's
// block alone, the block SSOR the whole matrix in the order of the rank colours.
void expectIterations(const std::string &pc, const BlockCgResult &result, const std::vector<PetscInt> &its) {
  int size;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  const PetscInt slowest = *std::max_element(its.begin(), its.end());
  for (std::size_t c = 0; c < its.size(); ++c) {
    if (pc == "jacobi" || size == 1)
      EXPECT_NEAR(result.iterations[c], pc == "ssor" ? slowest : its[c], 1) << "column " << c;
    else
      EXPECT_LE(result.iterations[c], slowest + 1) << "column " << c;
  }
}

PetscErrorCode blockCg(const std::string &pc, Mat A, const std::vector<Vec> &b, const std::vector<Vec> &x,
                       PetscReal rtol, const std::vector<PetscReal> &atol, PetscInt max_it,
                       BlockCgResult *result, const std::vector<Vec> *diagonal_shift = nullptr) {
  return pc == "ssor" ? blockSsorCg(A, b, x, rtol, atol, max_it, result, diagonal_shift)
                      : blockJacobiCg(A, b, x, rtol, atol, max_it, result, diagonal_shift);
}
} // namespace

class BlockCg : public ::testing::TestWithParam<std::string> {};

TEST_P(BlockCg, EachColumnAsItsOwnCgSmallColumnToItsOwnTolerance) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  Mat A;
  ASSERT_EQ(shiftedLaplacian(comm, 2.0, &A), 0);
  const double scales[3] = {1.0, 1e-6, 3.0}, rtol = 1e-8;
  std::vector<Vec> b(3), x(3);
  for (int c = 0; c < 3; ++c) {
    MatCreateVecs(A, &x[c], &b[c]);
    fill(b[c], scales[c], c);
    fill(x[c], 0.1 * scales[c], 2.0 * c); // a nonzero initial guess, as the viscous solve has
  }
  KSP ksp = referenceCg(comm, A, rtol, GetParam());
  std::vector<Vec> reference(3);
  std::vector<PetscInt> its(3);
  for (int c = 0; c < 3; ++c) {
    VecDuplicate(x[c], &reference[c]);
    VecCopy(x[c], reference[c]);
    ASSERT_EQ(KSPSolve(ksp, b[c], reference[c]), 0);
    KSPGetIterationNumber(ksp, &its[c]);
  }
  BlockCgResult result;
  ASSERT_EQ(blockCg(GetParam(), A, b, x, rtol, {0.0, 0.0, 0.0}, 1000, &result), 0);
  EXPECT_TRUE(result.converged);
  expectIterations(GetParam(), result, its);
  for (int c = 0; c < 3; ++c) {
    EXPECT_GT(result.iterations[c], 4) << "column " << c; // not solved by the initial guess
    EXPECT_LE(result.residual[c], rtol * result.rhs_norm[c]) << "column " << c;
    // both meet |r| <= rtol |b|; the condition number of this A is below 10
    EXPECT_LT(relativeDifference(x[c], reference[c]), 20 * rtol) << "column " << c;
    VecDestroy(&reference[c]);
  }
  KSPDestroy(&ksp);
  for (int c = 0; c < 3; ++c) {
    VecDestroy(&b[c]);
    VecDestroy(&x[c]);
  }
  MatDestroy(&A);
}

// Each column with its own diagonal, A + diag(s_c) (the viscous components, whose tangential wall terms
// differ on the diagonal only): column c must follow PETSc's Jacobi-CG on the assembled A + diag(s_c)
// (its iterations, its solution), so both the product and the Jacobi preconditioner take the shift.
TEST_P(BlockCg, PerColumnDiagonalShiftIsEachColumnsOwnOperator) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  Mat A;
  ASSERT_EQ(shiftedLaplacian(comm, 2.0, &A), 0);
  const double rtol = 1e-8;
  // shifts of either sign that keep every row dominant (the diagonal exceeds the off-diagonal sum by at
  // least 1); the large one on every 7th row is what Jacobi must see: with A's diagonal in the
  // preconditioner instead, column 1 took 44 iterations, not 21
  const double amplitude[3] = {0.0, 40.0, -0.9};
  std::vector<Vec> b(3), x(3), shift(3);
  for (int c = 0; c < 3; ++c) {
    MatCreateVecs(A, &x[c], &b[c]);
    VecDuplicate(b[c], &shift[c]);
    fill(b[c], 1.0, c);
    fill(x[c], 0.1, 2.0 * c);
    PetscInt rstart, rend;
    VecGetOwnershipRange(shift[c], &rstart, &rend);
    PetscScalar *ss;
    VecGetArray(shift[c], &ss);
    for (PetscInt g = rstart; g < rend; ++g) ss[g - rstart] = amplitude[c] * (g % 7 == 0 ? 1.0 : 0.02);
    VecRestoreArray(shift[c], &ss);
  }
  std::vector<Vec> reference(3);
  std::vector<PetscInt> its(3);
  Vec diagonal;
  MatCreateVecs(A, &diagonal, nullptr);
  MatGetDiagonal(A, diagonal);
  for (int c = 0; c < 3; ++c) {
    Mat Ac;
    MatDuplicate(A, MAT_COPY_VALUES, &Ac);
    Vec dc;
    VecDuplicate(diagonal, &dc);
    VecWAXPY(dc, 1.0, diagonal, shift[c]);
    MatDiagonalSet(Ac, dc, INSERT_VALUES);
    KSP ksp = referenceCg(comm, Ac, rtol, GetParam());
    VecDuplicate(x[c], &reference[c]);
    VecCopy(x[c], reference[c]);
    ASSERT_EQ(KSPSolve(ksp, b[c], reference[c]), 0);
    KSPGetIterationNumber(ksp, &its[c]);
    KSPDestroy(&ksp);
    VecDestroy(&dc);
    MatDestroy(&Ac);
  }
  BlockCgResult result;
  ASSERT_EQ(blockCg(GetParam(), A, b, x, rtol, {0.0, 0.0, 0.0}, 1000, &result, &shift), 0);
  EXPECT_TRUE(result.converged);
  expectIterations(GetParam(), result, its);
  for (int c = 0; c < 3; ++c) {
    EXPECT_LE(result.residual[c], rtol * result.rhs_norm[c]) << "column " << c;
    EXPECT_LT(relativeDifference(x[c], reference[c]), 20 * rtol) << "column " << c;
  }
  // the shifts matter: the solutions of the shifted columns differ from A's own by far more than rtol
  for (int c = 1; c < 3; ++c) {
    Vec plain;
    VecDuplicate(x[c], &plain);
    VecSet(plain, 0.0);
    BlockCgResult unshifted;
    ASSERT_EQ(blockCg(GetParam(), A, {b[c]}, {plain}, rtol, {0.0}, 1000, &unshifted), 0);
    EXPECT_GT(relativeDifference(plain, x[c]), 1e-3) << "column " << c;
    VecDestroy(&plain);
  }
  for (int c = 0; c < 3; ++c)
    for (Vec *v : {&b[c], &x[c], &shift[c], &reference[c]}) VecDestroy(v);
  VecDestroy(&diagonal);
  MatDestroy(&A);
}

TEST_P(BlockCg, IndefiniteOperatorIsReportedNotConverged) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  Mat A;
  ASSERT_EQ(shiftedLaplacian(comm, -3.0, &A), 0); // eigenvalues of both signs
  std::vector<Vec> b(2), x(2);
  for (int c = 0; c < 2; ++c) {
    MatCreateVecs(A, &x[c], &b[c]);
    fill(b[c], 1.0, c);
    VecSet(x[c], 0.0);
  }
  BlockCgResult result;
  ASSERT_EQ(blockCg(GetParam(), A, b, x, 1e-8, {0.0, 0.0}, 1000, &result), 0);
  EXPECT_FALSE(result.converged);
  EXPECT_TRUE(result.breakdown);
  for (int c = 0; c < 2; ++c) {
    VecDestroy(&b[c]);
    VecDestroy(&x[c]);
  }
  MatDestroy(&A);
}

INSTANTIATE_TEST_SUITE_P(Preconditioners, BlockCg, ::testing::Values("jacobi", "ssor"));

// Over-relaxed SSOR (omega 1.4, Eisenstat's trick with D' = D / omega) against PETSc's CG with PCSOR at
// the same omega: on one rank the same iterations within one, the same solution; and fewer iterations
// than at omega 1 on this weakly dominant operator (the point of the relaxation). On more ranks PETSc's
// SOR sweeps each rank's block alone (block Jacobi across ranks), while the block SSOR sweeps the whole
// matrix in the order of the rank colours: it must need no more iterations than the same solve on one
// rank (within 10 % plus one: the order differs; 21 against 19 on 3 ranks), and fewer than PETSc's
// per-rank SOR.
TEST(BlockSsorCg, RelaxedAsPetscSorAtTheSameOmegaAndAcrossRanksAsOnOneRank) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  int size;
  MPI_Comm_size(comm, &size);
  Mat A;
  ASSERT_EQ(shiftedLaplacian(comm, 0.2, &A), 0);
  const double rtol = 1e-8, omega = 1.4;
  Vec b, x, reference;
  MatCreateVecs(A, &x, &b);
  fill(b, 1.0, 0.0);
  VecSet(x, 0.0);
  VecDuplicate(x, &reference);
  VecSet(reference, 0.0);
  KSP ksp = referenceCg(comm, A, rtol, "ssor");
  PC pc;
  KSPGetPC(ksp, &pc);
  PCSORSetOmega(pc, omega);
  ASSERT_EQ(KSPSolve(ksp, b, reference), 0);
  PetscInt its;
  KSPGetIterationNumber(ksp, &its);
  BlockCgResult relaxed, plain;
  ASSERT_EQ(blockSsorCg(A, {b}, {x}, rtol, {0.0}, 1000, &relaxed, nullptr, nullptr, omega), 0);
  EXPECT_TRUE(relaxed.converged);
  EXPECT_LE(relaxed.residual[0], rtol * relaxed.rhs_norm[0]);
  EXPECT_LT(relativeDifference(x, reference), 100 * rtol);
  if (size == 1) {
    EXPECT_NEAR(relaxed.iterations[0], its, 1);
  } else {
    Mat A_one;
    ASSERT_EQ(shiftedLaplacian(PETSC_COMM_SELF, 0.2, &A_one), 0);
    Vec b_one, x_one;
    MatCreateVecs(A_one, &x_one, &b_one);
    fill(b_one, 1.0, 0.0);
    VecSet(x_one, 0.0);
    BlockCgResult one_rank;
    ASSERT_EQ(blockSsorCg(A_one, {b_one}, {x_one}, rtol, {0.0}, 1000, &one_rank, nullptr, nullptr, omega), 0);
    EXPECT_LE(relaxed.iterations[0], 1.1 * one_rank.iterations[0] + 1);
    EXPECT_LT(relaxed.iterations[0], its) << "PETSc's per-rank SOR: " << its;
    VecDestroy(&b_one);
    VecDestroy(&x_one);
    MatDestroy(&A_one);
  }
  VecSet(x, 0.0);
  ASSERT_EQ(blockSsorCg(A, {b}, {x}, rtol, {0.0}, 1000, &plain, nullptr, nullptr, 1.0), 0);
  EXPECT_LT(relaxed.iterations[0], plain.iterations[0]);
  KSPDestroy(&ksp);
  for (Vec *v : {&b, &x, &reference}) VecDestroy(v);
  MatDestroy(&A);
}

// What SSOR is for: on the same operator and right-hand sides it needs well under Jacobi's iterations
// (0.6 of them on the sloshing tank's viscous matrix, docs/performance.md), at one pass over A each.
TEST(BlockSsorCg, NeedsFewerIterationsThanJacobi) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  Mat A;
  ASSERT_EQ(shiftedLaplacian(comm, 0.5, &A), 0);
  std::vector<Vec> b(2), x(2);
  PetscInt its[2];
  for (int pc = 0; pc < 2; ++pc) {
    for (int c = 0; c < 2; ++c) {
      MatCreateVecs(A, &x[c], &b[c]);
      fill(b[c], 1.0, c);
      VecSet(x[c], 0.0);
    }
    BlockCgResult result;
    ASSERT_EQ(blockCg(pc ? "ssor" : "jacobi", A, b, x, 1e-8, {0.0, 0.0}, 1000, &result), 0);
    EXPECT_TRUE(result.converged);
    its[pc] = result.iterations[0];
    for (int c = 0; c < 2; ++c) {
      VecDestroy(&b[c]);
      VecDestroy(&x[c]);
    }
  }
  EXPECT_LT(its[1], 0.75 * its[0]) << "SSOR " << its[1] << " against Jacobi " << its[0];
  MatDestroy(&A);
}

// The margin rule picks Jacobi (and the block solve) for a dominant operator, BoomerAMG with reuse for a
// weakly dominant one, and Jacobi again: every switch gives a converged solve.
TEST(BlockJacobiCg, MarginRuleSwitchesBetweenJacobiAndReusedAmg) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  LinearSolver solver;
  ASSERT_EQ(solver.setUp(comm, "blocktest_", KSPCG, 1e-8), 0);
  solver.setJacobiMargin(0.2);
  solver.setReuse(10, 1.5);
  const double shifts[4] = {20.0, 0.01, 0.01, 20.0};
  const bool jacobi[4] = {true, false, false, true};
  for (int s = 0; s < 4; ++s) {
    Mat A;
    ASSERT_EQ(shiftedLaplacian(comm, shifts[s], &A), 0);
    PetscReal margin;
    ASSERT_EQ(dominanceMargin(A, &margin), 0);
    EXPECT_EQ(margin >= 0.2, jacobi[s]) << "margin " << margin;
    PetscInt rstart, rend;
    MatGetOwnershipRange(A, &rstart, &rend);
    std::vector<PetscInt> same_rows;
    for (PetscInt r = rstart; r < rend; ++r) same_rows.push_back(r);
    ASSERT_EQ(solver.setOperator(A, false, s > 0 ? &same_rows : nullptr), 0);
    EXPECT_EQ(solver.usingJacobi(), jacobi[s]) << "operator " << s;
    std::vector<Vec> b(2), x(2), ref(2, nullptr);
    for (int c = 0; c < 2; ++c) {
      MatCreateVecs(A, &x[c], &b[c]);
      fill(b[c], 1.0, c);
      VecSet(x[c], 0.0);
    }
    if (jacobi[s]) {
      std::vector<SolveReport> reports;
      ASSERT_EQ(solver.solveJacobiBlock(b, x, ref, "test", s, &reports, -1.0), 0);
      for (const SolveReport &r : reports) EXPECT_LE(r.residual, 1e-8 * r.rhs_norm);
    } else {
      for (int c = 0; c < 2; ++c) {
        SolveReport r;
        ASSERT_EQ(solver.solve(b[c], x[c], nullptr, "test", s, &r), 0);
        EXPECT_LE(r.residual, 1e-8 * r.rhs_norm);
      }
      // the second weakly dominant operator reuses the hierarchy of the first
      EXPECT_EQ(solver.rebuiltPreconditioner(), s == 1) << "operator " << s;
    }
    for (int c = 0; c < 2; ++c) {
      VecDestroy(&b[c]);
      VecDestroy(&x[c]);
    }
    MatDestroy(&A);
  }
}
