// Preconditioner reuse across a renumbering of the rows (LinearSolver::setReuse): the operator of the
// second "step" is the first one with its rows renumbered (reversed, so on 2 ranks every row changes
// rank). The reused preconditioner, applied through the permutation, is then exactly the first one:
// CG must need the same iterations and give the same solution, renumbered. Told the wrong rows (as if
// nothing had moved), the same preconditioner does not fit: the solver must notice (the solve exceeds
// 4x the fresh iteration count) and rebuild it, so the test can fail either way.
#include "granular_isph/linear_system.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

using namespace granular_isph;

namespace {
constexpr int kSide = 24, kPoints = kSide * kSide;

PetscInt localRows(MPI_Comm comm, PetscInt *rstart) {
  int rank, size;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const PetscInt n = kPoints / size + (rank < kPoints % size ? 1 : 0);
  *rstart = 0;
  MPI_Exscan(&n, rstart, 1, MPIU_INT, MPI_SUM, comm);
  if (rank == 0) *rstart = 0;
  return n;
}

// A shifted variable-coefficient 5-point Laplacian on a kSide x kSide grid, grid point g in row
// g (natural) or kPoints - 1 - g (reversed).
PetscErrorCode gridOperator(MPI_Comm comm, bool reversed, Mat *A, Vec *b) {
  PetscFunctionBeginUser;
  auto row_of = [&](int g) { return static_cast<PetscInt>(reversed ? kPoints - 1 - g : g); };
  PetscInt rstart;
  const PetscInt n = localRows(comm, &rstart);
  RowBuffer rows;
  std::vector<PetscScalar> rhs;
  for (PetscInt r = rstart; r < rstart + n; ++r) {
    const int g = static_cast<int>(reversed ? kPoints - 1 - r : r), ix = g % kSide, iy = g / kSide;
    const int nb[4][2] = {{ix - 1, iy}, {ix + 1, iy}, {ix, iy - 1}, {ix, iy + 1}};
    // x-couplings grow with y and the shift with g: no symmetry maps the grid onto its reversal
    const double wx = 1.0 + 20.0 * iy / kSide, shift = 0.05 + 5.0 * std::pow(double(g) / kPoints, 3);
    double diag = shift;
    for (int q = 0; q < 4; ++q)
      if (nb[q][0] >= 0 && nb[q][0] < kSide && nb[q][1] >= 0 && nb[q][1] < kSide) {
        const double w = q < 2 ? wx : 1.0;
        rows.add(row_of(nb[q][0] + kSide * nb[q][1]), -w);
        diag += w;
      }
    rows.add(r, diag);
    rows.endRow();
    rhs.push_back(std::cos(0.37 * g) + 0.1 * ix);
  }
  PetscCall(assembleMatrix(comm, &rows, A));
  PetscCall(MatCreateVecs(*A, nullptr, b));
  PetscScalar *bb;
  PetscCall(VecGetArray(*b, &bb));
  for (PetscInt k = 0; k < n; ++k) bb[k] = rhs[k];
  PetscCall(VecRestoreArray(*b, &bb));
  PetscFunctionReturn(0);
}

// The whole vector on every rank, indexed by grid point.
std::vector<double> byPoint(Vec x, bool reversed) {
  Vec all;
  VecScatter s;
  VecScatterCreateToAll(x, &s, &all);
  VecScatterBegin(s, x, all, INSERT_VALUES, SCATTER_FORWARD);
  VecScatterEnd(s, x, all, INSERT_VALUES, SCATTER_FORWARD);
  const PetscScalar *a;
  VecGetArrayRead(all, &a);
  std::vector<double> out(kPoints);
  for (int r = 0; r < kPoints; ++r) out[reversed ? kPoints - 1 - r : r] = a[r];
  VecRestoreArrayRead(all, &a);
  VecScatterDestroy(&s);
  VecDestroy(&all);
  return out;
}

struct Solved {
  PetscInt iterations;
  bool rebuilt;
  std::vector<double> x;
};

Solved solveWith(LinearSolver *solver, Mat A, Vec b, bool reversed,
                 const std::vector<PetscInt> *rows_before) {
  Vec x;
  MatCreateVecs(A, &x, nullptr);
  VecSet(x, 0.0);
  EXPECT_EQ(solver->setOperator(A, false, rows_before), 0);
  SolveReport report;
  EXPECT_EQ(solver->solve(b, x, nullptr, "test", 0, &report), 0);
  Solved out{report.iterations, solver->rebuiltPreconditioner(), byPoint(x, reversed)};
  VecDestroy(&x);
  return out;
}
} // namespace

TEST(PreconditionerReuse, RenumberedOperatorSameIterationsAndSolutionWrongRowsCostMore) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  Mat A1, A2;
  Vec b1, b2;
  ASSERT_EQ(gridOperator(comm, false, &A1, &b1), 0);
  ASSERT_EQ(gridOperator(comm, true, &A2, &b2), 0);
  PetscInt rstart;
  const PetscInt n = localRows(comm, &rstart);
  std::vector<PetscInt> moved(n), unmoved(n);
  for (PetscInt k = 0; k < n; ++k) {
    moved[k] = kPoints - 1 - (rstart + k); // reversed row r held grid point (and natural row) N-1-r
    unmoved[k] = rstart + k;
  }
  for (const bool wrong : {false, true}) {
    LinearSolver solver;
    ASSERT_EQ(solver.setUp(comm, "test_reuse_", KSPCG, 1e-10), 0);
    solver.setReuse(3, 100.0);
    const Solved first = solveWith(&solver, A1, b1, false, nullptr);
    const Solved second = solveWith(&solver, A2, b2, true, wrong ? &unmoved : &moved);
    PetscPrintf(comm, "fresh preconditioner %d iterations, reused with %s rows %d\n", int(first.iterations),
                wrong ? "wrong" : "the right", int(second.iterations));
    EXPECT_TRUE(first.rebuilt);
    // told the wrong rows, the reused preconditioner does not fit: its solve stops at 4x the fresh
    // iteration count (it took 231 iterations without that cap) and the solver rebuilds it; the
    // report counts both attempts
    EXPECT_EQ(second.rebuilt, wrong);
    if (!wrong) {
      EXPECT_EQ(second.iterations, first.iterations);
      double diff = 0.0, size = 0.0;
      for (int g = 0; g < kPoints; ++g) {
        diff = std::max(diff, std::fabs(second.x[g] - first.x[g]));
        size = std::max(size, std::fabs(first.x[g]));
      }
      EXPECT_LT(diff, 1e-10 * size);
      // serves at most 3 operators: the fourth gets a new preconditioner; rows unknown: new as well
      EXPECT_FALSE(solveWith(&solver, A1, b1, false, &moved).rebuilt);
      EXPECT_TRUE(solveWith(&solver, A2, b2, true, &moved).rebuilt);
      EXPECT_TRUE(solveWith(&solver, A2, b2, true, nullptr).rebuilt);
    } else {
      const PetscInt cap = std::max<PetscInt>(30, 4 * first.iterations);
      EXPECT_EQ(second.iterations, cap + first.iterations) << "first " << first.iterations;
      // a failed reuse pauses the reuse for as many operators as one preconditioner serves (3): each
      // of them gets its own; the next one tries again, and when that fails too (wrong rows again), the
      // pause is twice as long (6); a reuse that works ends the doubling
      bool a2 = true; // the last operator was A2
      const auto next = [&](const std::vector<PetscInt> *rows) {
        a2 = !a2;
        return solveWith(&solver, a2 ? A2 : A1, a2 ? b2 : b1, a2, rows).rebuilt;
      };
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(next(&moved)) << "first pause, operator " << k;
      EXPECT_TRUE(next(&unmoved)) << "the retried reuse failed and was rebuilt";
      for (int k = 0; k < 6; ++k) EXPECT_TRUE(next(&moved)) << "second pause, operator " << k;
      EXPECT_FALSE(next(&moved)) << "reused after the second pause";
    }
  }
  MatDestroy(&A1);
  MatDestroy(&A2);
  VecDestroy(&b1);
  VecDestroy(&b2);
}
