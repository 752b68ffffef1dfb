#include "granular_isph/linear_system.hpp"

#include "granular_isph/block_cg.hpp"
#include "granular_isph/errors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace granular_isph {

namespace {
struct LinearSystemEvents {
  PetscLogEvent assemble, pc_matrix;
};
const LinearSystemEvents &events() {
  static LinearSystemEvents e = [] {
    LinearSystemEvents v;
    PetscClassId id;
    PetscClassIdRegister("granular_isph", &id);
    PetscLogEventRegister("RowsToMatrix", id, &v.assemble);
    PetscLogEventRegister("NearestPairMat", id, &v.pc_matrix);
    return v;
  }();
  return e;
}

} // namespace

void RowBuffer::endRow() {
  // the open row is the tail of the diagonal block's arrays, with global columns: sorted and merged in
  // place, then its columns outside the range move to the off-diagonal block (only rows next to
  // another rank's particles have any)
  const std::size_t begin = static_cast<std::size_t>(di.back());
  PetscInt *cols = dj.data() + begin;
  PetscScalar *vals = da.data() + begin;
  const std::size_t end = dj.size() - begin;
  // descents before the last entry (the diagonal, which the assemblies add last), then with it
  std::size_t descents = 0;
  for (std::size_t e = 1; e + 1 < end; ++e) descents += cols[e - 1] >= cols[e];
  const bool last_out_of_place = end > 1 && cols[end - 2] >= cols[end - 1];
  std::size_t out = end;
  if (descents == 0 && last_out_of_place) {
    // Sorted but for the last entry (every row without ghost columns): one binary search and one block
    // move give the row the insertion sort below would (a column equal to the last one, a periodic
    // image, takes its value in the order added).
    const PetscInt c = cols[end - 1];
    const PetscScalar v = vals[end - 1];
    const auto at = static_cast<std::size_t>(std::upper_bound(cols, cols + end - 1, c) - cols);
    if (at > 0 && cols[at - 1] == c) {
      vals[at - 1] += v;
      out = end - 1;
    } else {
      std::move_backward(cols + at, cols + end - 1, cols + end);
      std::move_backward(vals + at, vals + end - 1, vals + end);
      cols[at] = c;
      vals[at] = v;
    }
    descents = 0;
  } else {
    descents += last_out_of_place;
  }
  if (descents > 0 && descents <= kFewDescents) {
    // Nearly sorted (the neighbour list gives owned columns in ascending order; the diagonal, added
    // last, and ghost columns are out of place): a stable insertion sort costs the row length plus the
    // moves, far less than a general sort.
    for (std::size_t e = 1; e < end; ++e) {
      const PetscInt c = cols[e];
      const PetscScalar v = vals[e];
      std::size_t k = e;
      for (; k > 0 && cols[k - 1] > c; --k) {
        cols[k] = cols[k - 1];
        vals[k] = vals[k - 1];
      }
      cols[k] = c;
      vals[k] = v;
    }
    // repeated columns (equal neighbours through two periodic images), summed in the order added
    out = 0;
    for (std::size_t e = 0; e < end; ++e) {
      if (out > 0 && cols[out - 1] == cols[e]) {
        vals[out - 1] += vals[e];
      } else {
        cols[out] = cols[e];
        vals[out] = vals[e];
        ++out;
      }
    }
  } else if (descents > 0) {
    // sort keys (column, position) packed in one integer: cheap compares, the values follow by position
    scratch_.clear();
    for (std::size_t e = 0; e < end; ++e) scratch_.push_back((static_cast<std::uint64_t>(cols[e]) << 32) | e);
    std::sort(scratch_.begin(), scratch_.end());
    values_.assign(vals, vals + end);
    out = 0;
    for (const std::uint64_t key : scratch_) {
      const auto c = static_cast<PetscInt>(key >> 32);
      const PetscScalar v = values_[key & 0xffffffffu];
      if (out > 0 && cols[out - 1] == c) {
        vals[out - 1] += v;
      } else {
        cols[out] = c;
        vals[out] = v;
        ++out;
      }
    }
  }
  // sorted: the columns below the range, in it, above it
  std::size_t lo = 0, hi = out;
  while (lo < out && cols[lo] < first_) ++lo;
  while (hi > lo && cols[hi - 1] >= end_) --hi;
  oj.insert(oj.end(), cols, cols + lo);
  oa.insert(oa.end(), vals, vals + lo);
  oj.insert(oj.end(), cols + hi, cols + out);
  oa.insert(oa.end(), vals + hi, vals + out);
  if (lo == 0) { // nearly every row: the entries stay where they are
    for (std::size_t e = 0; e < hi; ++e) cols[e] -= first_;
  } else {
    for (std::size_t e = lo; e < hi; ++e) {
      cols[e - lo] = cols[e] - first_;
      vals[e - lo] = vals[e];
    }
  }
  dj.resize(begin + (hi - lo));
  da.resize(begin + (hi - lo));
  // |row| sum and dominance margin, in the order of MatNorm / dominanceMargin (diagonal block, then
  // off-diagonal block); the diagonal is the local column of this row
  const PetscInt k = numRows();
  PetscReal sum = 0.0, diag = 0.0, off = 0.0;
  // both sums in registers (x + 0.0 is x here: the sums are never -0), not one picked by address
  for (std::size_t e = static_cast<std::size_t>(di.back()); e < dj.size(); ++e) {
    const PetscReal a = std::fabs(da[e]);
    const bool on_diagonal = dj[e] == k;
    sum += a;
    diag += on_diagonal ? a : 0.0;
    off += on_diagonal ? 0.0 : a;
  }
  for (std::size_t e = static_cast<std::size_t>(oi.back()); e < oj.size(); ++e) {
    sum += std::fabs(oa[e]);
    off += std::fabs(oa[e]);
  }
  stats_.max_abs_row_sum = std::max(stats_.max_abs_row_sum, sum);
  stats_.min_margin = std::min(stats_.min_margin, diag > 0 ? (diag - off) / diag : -1.0);
  di.push_back(static_cast<PetscInt>(dj.size()));
  oi.push_back(static_cast<PetscInt>(oj.size()));
}

void RowBuffer::row(PetscInt k, std::vector<PetscInt> *cols, std::vector<PetscScalar> *vals) const {
  cols->clear();
  vals->clear();
  PetscInt d = di[k], o = oi[k];
  // merge the two sorted blocks: off-diagonal columns below the range come first
  while (d < di[k + 1] || o < oi[k + 1]) {
    const bool take_o = o < oi[k + 1] && (d == di[k + 1] || oj[o] < dj[d] + first_);
    cols->push_back(take_o ? oj[o] : dj[d] + first_);
    vals->push_back(take_o ? oa[o++] : da[d++]);
  }
}

namespace {
// CSR arrays handed to PETSc without a copy; they live as long as the matrix (freed by its container).
// (Recycling a destroyed matrix's arrays for the next one was tried: in runs of 5 to 10 steps the
// kernel's zeroing of the recycled sets' pages cost more than fresh allocations; docs/performance.md.)
struct CsrArrays {
  CsrVector<PetscInt> di, dj, oi, oj;
  CsrVector<PetscScalar> da, oa;
};
PetscErrorCode destroyCsrArrays(void *p) {
  delete static_cast<CsrArrays *>(p);
  return 0;
}

// Creates the matrix on `csr` (diagonal block with local columns, off-diagonal block with global
// columns, rows sorted) without copying it; the matrix owns `csr` from here on.
PetscErrorCode matrixFromCsr(MPI_Comm comm, PetscInt n, CsrArrays *csr, Mat *A) {
  PetscFunctionBeginUser;
  int size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  // PETSc wants valid pointers even for empty arrays
  for (auto *v : {&csr->dj, &csr->oj}) v->reserve(1);
  for (auto *v : {&csr->da, &csr->oa}) v->reserve(1);
  if (size == 1)
    PetscCall(MatCreateSeqAIJWithArrays(comm, n, n, csr->di.data(), csr->dj.data(), csr->da.data(), A));
  else
    PetscCall(MatCreateMPIAIJWithSplitArrays(comm, n, n, PETSC_DETERMINE, PETSC_DETERMINE, csr->di.data(),
                                             csr->dj.data(), csr->da.data(), csr->oi.data(), csr->oj.data(),
                                             csr->oa.data(), A));
  PetscContainer container;
  PetscCall(PetscContainerCreate(comm, &container));
  PetscCall(PetscContainerSetPointer(container, csr));
  PetscCall(PetscContainerSetUserDestroy(container, destroyCsrArrays));
  PetscCall(PetscObjectCompose(reinterpret_cast<PetscObject>(*A), "granular_isph_csr",
                               reinterpret_cast<PetscObject>(container)));
  PetscCall(PetscContainerDestroy(&container));
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode assembleMatrix(MPI_Comm comm, RowBuffer *rows, Mat *A) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(events().assemble, 0, 0, 0, 0));
  const PetscInt n = rows->numRows();
  PetscInt rstart = 0;
  PetscCallMPI(MPI_Exscan(&n, &rstart, 1, MPIU_INT, MPI_SUM, comm));
  int rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) rstart = 0;
  const PetscInt rend = rstart + n;
  auto *csr = new CsrArrays;
  int size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  // The rows are sorted and unique (endRow). Split on this rank's rows, they are the matrix's arrays:
  // PETSc takes them as they are (without the per-entry search of MatSetValues, which was about 15 % of
  // a step), and the buffer is left with empty arrays. On one rank every column is local.
  const bool split_here = n == 0 || (rows->firstColumn() == rstart &&
                                     (rows->endColumn() == rend || (size == 1 && rows->oj.empty())));
  if (split_here) {
    std::swap(csr->di, rows->di);
    std::swap(csr->dj, rows->dj);
    std::swap(csr->da, rows->da);
    std::swap(csr->oi, rows->oi);
    std::swap(csr->oj, rows->oj);
    std::swap(csr->oa, rows->oa);
    rows->clear();
  } else {
    csr->di.assign(1, 0);
    csr->oi.assign(1, 0);
    std::vector<PetscInt> cols;
    std::vector<PetscScalar> vals;
    for (PetscInt k = 0; k < n; ++k) {
      rows->row(k, &cols, &vals);
      for (std::size_t e = 0; e < cols.size(); ++e) {
        const PetscInt c = cols[e];
        if (c >= rstart && c < rend) {
          csr->dj.push_back(c - rstart);
          csr->da.push_back(vals[e]);
        } else {
          csr->oj.push_back(c);
          csr->oa.push_back(vals[e]);
        }
      }
      csr->di.push_back(static_cast<PetscInt>(csr->dj.size()));
      csr->oi.push_back(static_cast<PetscInt>(csr->oj.size()));
    }
  }
  PetscCall(matrixFromCsr(comm, n, csr, A));
  PetscCall(PetscLogEventEnd(events().assemble, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

namespace {
// The local CSR blocks of an AIJ matrix, read in place: the diagonal block (local columns) and, in
// parallel, the off-diagonal block (compressed columns, global index garray[c]).
struct CsrView {
  Mat Ad = nullptr, Ao = nullptr;
  PetscInt n = 0, nghost = 0;
  const PetscInt *di = nullptr, *dj = nullptr, *oi = nullptr, *oj = nullptr, *garray = nullptr;
  const PetscScalar *da = nullptr, *oa = nullptr;
};

PetscErrorCode getCsr(Mat A, CsrView *v) {
  PetscFunctionBeginUser;
  PetscBool mpi = PETSC_FALSE, done = PETSC_FALSE;
  PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(A), MATMPIAIJ, &mpi));
  if (mpi) {
    PetscCall(MatMPIAIJGetSeqAIJ(A, &v->Ad, &v->Ao, &v->garray));
    PetscInt rows;
    PetscCall(MatGetSize(v->Ao, &rows, &v->nghost));
    PetscCall(MatGetRowIJ(v->Ao, 0, PETSC_FALSE, PETSC_FALSE, &rows, &v->oi, &v->oj, &done));
    PetscCall(MatSeqAIJGetArrayRead(v->Ao, &v->oa));
  } else {
    v->Ad = A;
  }
  PetscCall(MatGetRowIJ(v->Ad, 0, PETSC_FALSE, PETSC_FALSE, &v->n, &v->di, &v->dj, &done));
  PetscCall(MatSeqAIJGetArrayRead(v->Ad, &v->da));
  PetscFunctionReturn(0);
}

PetscErrorCode restoreCsr(CsrView *v) {
  PetscFunctionBeginUser;
  PetscBool done;
  PetscInt rows;
  PetscCall(MatSeqAIJRestoreArrayRead(v->Ad, &v->da));
  PetscCall(MatRestoreRowIJ(v->Ad, 0, PETSC_FALSE, PETSC_FALSE, &rows, &v->di, &v->dj, &done));
  if (v->Ao) {
    PetscCall(MatSeqAIJRestoreArrayRead(v->Ao, &v->oa));
    PetscCall(MatRestoreRowIJ(v->Ao, 0, PETSC_FALSE, PETSC_FALSE, &rows, &v->oi, &v->oj, &done));
  }
  PetscFunctionReturn(0);
}

// Largest off-diagonal magnitude of every local row of A, and of the rows of its off-rank columns
// (indexed like the off-diagonal block's columns).
PetscErrorCode rowMaxima(Mat A, const CsrView &v, std::vector<PetscReal> *local,
                         std::vector<PetscReal> *ghost) {
  PetscFunctionBeginUser;
  local->assign(v.n, 0.0);
  for (PetscInt k = 0; k < v.n; ++k) {
    PetscReal big = 0.0;
    for (PetscInt e = v.di[k]; e < v.di[k + 1]; ++e)
      if (v.dj[e] != k) big = std::max(big, std::fabs(v.da[e]));
    if (v.Ao)
      for (PetscInt e = v.oi[k]; e < v.oi[k + 1]; ++e) big = std::max(big, std::fabs(v.oa[e]));
    (*local)[k] = big;
  }
  ghost->clear();
  if (!v.Ao) PetscFunctionReturn(0);
  Vec m, g;
  IS from;
  VecScatter scatter;
  PetscCall(MatCreateVecs(A, nullptr, &m));
  PetscScalar *mm;
  PetscCall(VecGetArray(m, &mm));
  std::copy(local->begin(), local->end(), mm);
  PetscCall(VecRestoreArray(m, &mm));
  PetscCall(ISCreateGeneral(PETSC_COMM_SELF, v.nghost, v.garray, PETSC_USE_POINTER, &from));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, v.nghost, &g));
  PetscCall(VecScatterCreate(m, from, g, nullptr, &scatter));
  PetscCall(VecScatterBegin(scatter, m, g, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(scatter, m, g, INSERT_VALUES, SCATTER_FORWARD));
  const PetscScalar *gg;
  PetscCall(VecGetArrayRead(g, &gg));
  ghost->assign(gg, gg + v.nghost);
  PetscCall(VecRestoreArrayRead(g, &gg));
  PetscCall(VecScatterDestroy(&scatter));
  PetscCall(VecDestroy(&g));
  PetscCall(ISDestroy(&from));
  PetscCall(VecDestroy(&m));
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode nearestPairMatrix(Mat A, double threshold, Mat *P) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(events().pc_matrix, A, 0, 0, 0));
  CsrView v;
  PetscCall(getCsr(A, &v));
  std::vector<PetscReal> m, m_ghost;
  PetscCall(rowMaxima(A, v, &m, &m_ghost));
  auto *csr = new CsrArrays;
  csr->di.resize(v.n + 1);
  csr->oi.resize(v.n + 1);
  csr->di[0] = csr->oi[0] = 0;
  for (PetscInt k = 0; k < v.n; ++k) {
    PetscScalar diag = 0.0;
    std::size_t diag_at = csr->dj.size();
    bool has_diag = false;
    for (PetscInt e = v.di[k]; e < v.di[k + 1]; ++e) {
      const PetscInt c = v.dj[e];
      if (c == k || (!has_diag && c > k)) { // the diagonal's place (A need not store it)
        diag_at = csr->dj.size();
        has_diag = true;
        csr->dj.push_back(k);
        csr->da.push_back(0.0);
      }
      if (c == k) {
        diag += v.da[e];
      } else if (std::fabs(v.da[e]) >= threshold * std::min(m[k], m[c])) {
        csr->dj.push_back(c);
        csr->da.push_back(v.da[e]);
      } else {
        diag += v.da[e]; // lumped: the row sum is kept
      }
    }
    if (!has_diag) {
      diag_at = csr->dj.size();
      csr->dj.push_back(k);
      csr->da.push_back(0.0);
    }
    if (v.Ao)
      for (PetscInt e = v.oi[k]; e < v.oi[k + 1]; ++e) {
        if (std::fabs(v.oa[e]) >= threshold * std::min(m[k], m_ghost[v.oj[e]])) {
          csr->oj.push_back(v.garray[v.oj[e]]);
          csr->oa.push_back(v.oa[e]);
        } else {
          diag += v.oa[e];
        }
      }
    csr->da[diag_at] = diag;
    csr->di[k + 1] = static_cast<PetscInt>(csr->dj.size());
    csr->oi[k + 1] = static_cast<PetscInt>(csr->oj.size());
  }
  PetscCall(restoreCsr(&v));
  PetscCall(matrixFromCsr(PetscObjectComm(reinterpret_cast<PetscObject>(A)), v.n, csr, P));
  PetscCall(PetscLogEventEnd(events().pc_matrix, A, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode dominanceMargin(Mat A, PetscReal *margin) {
  PetscFunctionBeginUser;
  CsrView v;
  PetscCall(getCsr(A, &v));
  PetscReal worst = PETSC_MAX_REAL;
  for (PetscInt k = 0; k < v.n; ++k) {
    PetscReal diag = 0.0, off = 0.0;
    for (PetscInt e = v.di[k]; e < v.di[k + 1]; ++e) (v.dj[e] == k ? diag : off) += std::fabs(v.da[e]);
    if (v.Ao)
      for (PetscInt e = v.oi[k]; e < v.oi[k + 1]; ++e) off += std::fabs(v.oa[e]);
    worst = std::min(worst, diag > 0 ? (diag - off) / diag : -1.0);
  }
  PetscCall(restoreCsr(&v));
  PetscCallMPI(MPI_Allreduce(&worst, margin, 1, MPIU_REAL, MPI_MIN,
                             PetscObjectComm(reinterpret_cast<PetscObject>(A))));
  PetscFunctionReturn(0);
}

PetscErrorCode updateMatrixValues(const RowBuffer &rows, Mat A) {
  PetscFunctionBeginUser;
  PetscInt rstart, rend;
  PetscCall(MatGetOwnershipRange(A, &rstart, &rend));
  PetscCheck(rend - rstart == rows.numRows(), PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ,
             "updateMatrixValues: %d rows for a matrix of %d local rows", static_cast<int>(rows.numRows()),
             static_cast<int>(rend - rstart));
  std::vector<PetscInt> cols;
  std::vector<PetscScalar> vals;
  for (PetscInt k = 0; k < rows.numRows(); ++k) {
    const PetscInt row = rstart + k;
    rows.row(k, &cols, &vals);
    PetscCall(MatSetValues(A, 1, &row, static_cast<PetscInt>(cols.size()), cols.data(), vals.data(),
                           INSERT_VALUES));
  }
  PetscCall(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(0);
}

LinearSolver::~LinearSolver() {
  (void)destroyInner();
  if (pc_mat_) MatDestroy(&pc_mat_);
  if (null_space_) MatNullSpaceDestroy(&null_space_);
  if (ksp_) KSPDestroy(&ksp_);
}

namespace {
// BoomerAMG settings for SPH matrices (about 30-80 entries a row in 3D): HMIS coarsening, ext+i
// interpolation truncated to 4 entries and one level of aggressive coarsening. On a 53k-particle 3D
// tank they cut the step from 1.17 to 0.74 s, mostly AMG set-up (docs/performance.md). The coarsest
// level is relaxed (symmetric SOR/Jacobi) instead of solved by Gaussian elimination: the pure-Neumann
// PPE is singular, and on some coarsenings its coarsest matrix is exactly singular too, so elimination
// stops with "Error in HYPRE solver, error code 1" (seen at step 26 of the 3D pipe on a 4 x 9 x 9 cell
// grid, docs/verification.md). They are defaults only: given on the command line, the user's values
// win; with another PC they are not set.
PetscErrorCode setBoomerAmgDefaults(const std::string &prefix) {
  PetscFunctionBeginUser;
  char value[64] = "";
  PetscBool set = PETSC_FALSE;
  PetscCall(PetscOptionsGetString(nullptr, prefix.c_str(), "-pc_type", value, sizeof value, &set));
  if (set && std::string(value) != PCHYPRE) PetscFunctionReturn(0);
  PetscCall(PetscOptionsGetString(nullptr, prefix.c_str(), "-pc_hypre_type", value, sizeof value, &set));
  if (set && std::string(value) != "boomeramg") PetscFunctionReturn(0);
  const char *const defaults[][2] = {{"pc_hypre_boomeramg_coarsen_type", "HMIS"},
                                     {"pc_hypre_boomeramg_interp_type", "ext+i"},
                                     {"pc_hypre_boomeramg_P_max", "4"},
                                     {"pc_hypre_boomeramg_agg_nl", "1"},
                                     {"pc_hypre_boomeramg_relax_type_coarse", "symmetric-SOR/Jacobi"}};
  for (const auto &d : defaults) {
    const std::string name = "-" + prefix + d[0];
    PetscBool given = PETSC_FALSE;
    PetscCall(PetscOptionsHasName(nullptr, nullptr, name.c_str(), &given));
    if (!given) PetscCall(PetscOptionsSetValue(nullptr, name.c_str(), d[1]));
  }
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode LinearSolver::setUp(MPI_Comm comm, const std::string &prefix, KSPType type, PetscReal rtol) {
  PetscFunctionBeginUser;
  PetscCall(setBoomerAmgDefaults(prefix));
  PetscCall(KSPCreate(comm, &ksp_));
  PetscCall(KSPSetOptionsPrefix(ksp_, prefix.c_str()));
  PetscCall(KSPSetType(ksp_, type));
  PC pc;
  PetscCall(KSPGetPC(ksp_, &pc));
  PetscCall(PCSetType(pc, PCHYPRE));
  PetscCall(PCHYPRESetType(pc, "boomeramg"));
  PetscCall(KSPSetTolerances(ksp_, rtol, 1e-50, 1e10, 1000));
  PetscCall(KSPSetInitialGuessNonzero(ksp_, PETSC_TRUE));
  PetscCall(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED));
  PetscCall(KSPSetFromOptions(ksp_));
  PetscCall(PetscOptionsHasName(nullptr, prefix.c_str(), "-pc_type", &user_pc_type_));
  prefix_ = prefix;
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::releaseOperator(Mat *A) {
  PetscFunctionBeginUser;
  PetscCall(KSPSetOperators(ksp_, nullptr, nullptr));
  op_ = nullptr;
  if (*A) PetscCall(MatDestroy(A));
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::setOperator(Mat A, bool constant_null_space,
                                         const std::vector<PetscInt> *rows_before, const RowStats *stats) {
  PetscFunctionBeginUser;
  if (null_space_) PetscCall(MatNullSpaceDestroy(&null_space_));
  if (constant_null_space) {
    PetscCall(MatNullSpaceCreate(PetscObjectComm(reinterpret_cast<PetscObject>(A)), PETSC_TRUE, 0, nullptr,
                                 &null_space_));
    PetscCall(MatSetNullSpace(A, null_space_));
  }
  // particles migrate, so the local size changes from step to step: the KSP then needs a reset.
  // KSPReset is collective, and a migration between two ranks leaves the others' sizes as they were:
  // every rank resets when any size changed (resetting on the changed ranks alone hung 3-rank runs at
  // the first such step, in the next solve's first collective)
  PetscInt m, n, M, N;
  PetscCall(MatGetLocalSize(A, &m, &n));
  PetscCall(MatGetSize(A, &M, &N));
  int resized = m != local_rows_ || M != global_rows_ ? 1 : 0;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &resized, 1, MPI_INT, MPI_MAX,
                             PetscObjectComm(reinterpret_cast<PetscObject>(A))));
  if (resized) PetscCall(KSPReset(ksp_));
  local_rows_ = m;
  global_rows_ = M;
  op_ = A;
  op_norm_ = -1.0; // |A|_inf, computed at the first solve with this operator and kept for the others
  op_norm_local_ = stats ? stats->max_abs_row_sum : -1.0;
  if (jacobi_margin_ > 0 && !user_pc_type_) {
    PetscReal margin;
    if (stats)
      PetscCallMPI(MPI_Allreduce(&stats->min_margin, &margin, 1, MPIU_REAL, MPI_MIN,
                                 PetscObjectComm(reinterpret_cast<PetscObject>(A))));
    else
      PetscCall(dominanceMargin(A, &margin));
    const bool jacobi = margin >= jacobi_margin_;
    margin_ = margin;
    // (the PetscInfo macro casts old-style, which -Werror refuses)
    PetscCall(PetscInfo_Private(
        PETSC_FUNCTION_NAME, reinterpret_cast<PetscObject>(ksp_), "%s: dominance margin %g, rule %g: %s\n",
        prefix_.c_str(), static_cast<double>(margin), jacobi_margin_, jacobi ? "Jacobi" : "BoomerAMG"));
    if (jacobi != jacobi_) {
      PC pc;
      PetscCall(KSPGetPC(ksp_, &pc));
      if (jacobi) {
        // an earlier hierarchy is of no use to a Jacobi operator, and one built later starts afresh
        PetscCall(destroyInner());
        shell_ = false;
      }
      PetscCall(PCSetType(pc, jacobi ? PCJACOBI : PCHYPRE));
      if (!jacobi) {
        PetscCall(PCHYPRESetType(pc, "boomeramg"));
        PetscCall(PCSetFromOptions(pc)); // the -<prefix>pc_hypre_boomeramg_* options again
      }
      jacobi_ = jacobi;
    }
  }
  if (reusing()) {
    PetscCall(setReusedOperator(A, rows_before));
    PetscFunctionReturn(0);
  }
  rebuilt_ = true;
  if (pc_mat_) PetscCall(MatDestroy(&pc_mat_));
  // Jacobi (by the margin rule or the user's -pc_type) takes A's own diagonal: the lumped one of the
  // surrogate would be its row sums
  PC pc;
  PetscBool pc_jacobi = PETSC_FALSE;
  PetscCall(KSPGetPC(ksp_, &pc));
  PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(pc), PCJACOBI, &pc_jacobi));
  if (pc_matrix_ == PcMatrix::Nearest && !pc_jacobi)
    PetscCall(nearestPairMatrix(A, pc_matrix_threshold_, &pc_mat_));
  PetscCall(KSPSetOperators(ksp_, A, pc_mat_ ? pc_mat_ : A));
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::destroyInner() {
  PetscFunctionBeginUser;
  local_perm_.clear();
  if (to_inner_) PetscCall(VecScatterDestroy(&to_inner_));
  if (inner_rows_) PetscCall(VecDestroy(&inner_rows_));
  if (inner_x_) PetscCall(VecDestroy(&inner_x_));
  if (inner_y_) PetscCall(VecDestroy(&inner_y_));
  if (inner_) PetscCall(PCDestroy(&inner_));
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::buildInner(Mat A) {
  PetscFunctionBeginUser;
  PetscCall(destroyInner());
  PetscCall(PCCreate(PetscObjectComm(reinterpret_cast<PetscObject>(A)), &inner_));
  PetscCall(PCSetOptionsPrefix(inner_, prefix_.c_str()));
  PetscCall(PCSetType(inner_, PCHYPRE));
  PetscCall(PCHYPRESetType(inner_, "boomeramg"));
  PetscCall(PCSetFromOptions(inner_)); // the user's -<prefix>pc_* options
  PetscBool jacobi = PETSC_FALSE;
  PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(inner_), PCJACOBI, &jacobi));
  if (pc_mat_) PetscCall(MatDestroy(&pc_mat_));
  if (pc_matrix_ == PcMatrix::Nearest && !jacobi)
    PetscCall(nearestPairMatrix(A, pc_matrix_threshold_, &pc_mat_));
  Mat P = pc_mat_ ? pc_mat_ : A;
  PetscCall(PCSetOperators(inner_, P, P));
  PetscCall(PCSetUp(inner_));
  PetscCall(MatCreateVecs(P, &inner_x_, &inner_y_));
  // the rows of this operator are the inner preconditioner's own
  PetscCall(MatCreateVecs(A, &inner_rows_, nullptr));
  PetscInt rstart, rend;
  PetscCall(VecGetOwnershipRange(inner_rows_, &rstart, &rend));
  PetscScalar *r;
  PetscCall(VecGetArray(inner_rows_, &r));
  for (PetscInt k = rstart; k < rend; ++k) r[k - rstart] = static_cast<PetscScalar>(k);
  PetscCall(VecRestoreArray(inner_rows_, &r));
  PetscCall(MatGetSize(A, &inner_global_, nullptr));
  inner_uses_ = 0;
  fresh_its_ = -1;
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::mapRows(Mat A, const std::vector<PetscInt> &rows_before, bool *mapped) {
  PetscFunctionBeginUser;
  MPI_Comm comm = PetscObjectComm(reinterpret_cast<PetscObject>(A));
  PetscInt n, before_rows;
  PetscCall(MatGetLocalSize(A, &n, nullptr));
  PetscCall(VecGetSize(inner_rows_, &before_rows));
  PetscInt bad = static_cast<PetscInt>(rows_before.size()) != n;
  for (PetscInt k = 0; k < n && !bad; ++k) bad = rows_before[k] < 0 || rows_before[k] >= before_rows;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPIU_INT, MPI_MAX, comm));
  *mapped = !bad;
  if (bad) PetscFunctionReturn(0);
  // inner row of each current row = inner row of the row it had before (inner_rows_ is in the
  // previous operator's layout, so this is a gather across ranks)
  IS from, current, target;
  Vec gathered, rows;
  VecScatter gather;
  PetscCall(ISCreateGeneral(PETSC_COMM_SELF, n, rows_before.data(), PETSC_USE_POINTER, &from));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, n, &gathered));
  PetscCall(VecScatterCreate(inner_rows_, from, gathered, nullptr, &gather));
  PetscCall(VecScatterBegin(gather, inner_rows_, gathered, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(gather, inner_rows_, gathered, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterDestroy(&gather));
  PetscCall(ISDestroy(&from));
  PetscCall(MatCreateVecs(A, &rows, nullptr));
  PetscCall(VecCopy(gathered, rows)); // same local length: copies the local part
  std::vector<PetscInt> inner_row(n);
  const PetscScalar *g;
  PetscCall(VecGetArrayRead(gathered, &g));
  for (PetscInt k = 0; k < n; ++k) inner_row[k] = static_cast<PetscInt>(std::llround(g[k]));
  PetscCall(VecRestoreArrayRead(gathered, &g));
  PetscCall(VecDestroy(&gathered));
  PetscCall(VecDestroy(&inner_rows_));
  inner_rows_ = rows;
  if (to_inner_) PetscCall(VecScatterDestroy(&to_inner_));
  local_perm_.clear();
  // Usually every row's inner row is on the same rank (few particles change rank in a step): then the
  // permutation is a local copy, without the communication of a scatter.
  PetscInt istart, iend;
  PetscCall(VecGetOwnershipRange(inner_x_, &istart, &iend));
  PetscInt remote = iend - istart != n;
  for (PetscInt k = 0; k < n && !remote; ++k) remote = inner_row[k] < istart || inner_row[k] >= iend;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &remote, 1, MPIU_INT, MPI_MAX, comm));
  if (!remote) {
    local_perm_.resize(n);
    for (PetscInt k = 0; k < n; ++k) local_perm_[k] = inner_row[k] - istart;
    PetscFunctionReturn(0);
  }
  PetscInt rstart;
  PetscCall(VecGetOwnershipRange(rows, &rstart, nullptr));
  PetscCall(ISCreateStride(PETSC_COMM_SELF, n, rstart, 1, &current));
  PetscCall(ISCreateGeneral(PETSC_COMM_SELF, n, inner_row.data(), PETSC_USE_POINTER, &target));
  PetscCall(VecScatterCreate(rows, current, inner_x_, target, &to_inner_));
  PetscCall(ISDestroy(&current));
  PetscCall(ISDestroy(&target));
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::setReusedOperator(Mat A, const std::vector<PetscInt> *rows_before) {
  PetscFunctionBeginUser;
  if (!shell_) {
    PC pc;
    PetscCall(KSPGetPC(ksp_, &pc));
    PetscCall(PCSetType(pc, PCSHELL));
    PetscCall(PCShellSetContext(pc, this));
    PetscCall(PCShellSetApply(pc, applyReused));
    PetscCall(PCShellSetName(pc, "reused: the preconditioner of an earlier operator, rows permuted"));
    shell_ = true;
  }
  if (inner_uses_ == 1) fresh_its_ = op_its_;
  PetscInt M, n;
  PetscCall(MatGetSize(A, &M, nullptr));
  PetscCall(MatGetLocalSize(A, &n, nullptr));
  // A rank without rows (no fluid particle: the flume's sand starts at one end) gets no rows_before
  // from its caller; it has nothing to map. Whether the rows are known is decided by all ranks
  // together: mapRows and buildInner are collective.
  static const std::vector<PetscInt> no_rows;
  if (!rows_before && n == 0) rows_before = &no_rows;
  PetscInt known = rows_before ? 1 : 0;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &known, 1, MPIU_INT, MPI_MIN,
                             PetscObjectComm(reinterpret_cast<PetscObject>(A))));
  // every term is the same on all ranks (global sizes, iteration counts, the caller's state)
  // after a reused preconditioner failed, the next reuse_max_ operators get their own (backoff_)
  const bool backing_off = backoff_ > 0;
  if (backing_off) --backoff_;
  bool rebuild = discard_ || backing_off || !inner_ || !known || inner_uses_ >= reuse_max_ ||
                 M != inner_global_ || (fresh_its_ >= 0 && op_its_ > reuse_growth_ * fresh_its_);
  if (!rebuild) {
    bool mapped = false;
    PetscCall(mapRows(A, *rows_before, &mapped));
    rebuild = !mapped;
  }
  if (rebuild) PetscCall(buildInner(A));
  discard_ = false;
  ++inner_uses_;
  op_its_ = 0;
  rebuilt_ = rebuild;
  PetscCall(KSPSetOperators(ksp_, A, A));
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::applyReused(PC pc, Vec x, Vec y) {
  PetscFunctionBeginUser;
  LinearSolver *s = nullptr;
  PetscCall(PCShellGetContext(pc, &s));
  if (!s->local_perm_.empty()) {
    const PetscInt n = static_cast<PetscInt>(s->local_perm_.size());
    const PetscInt *perm = s->local_perm_.data();
    const PetscScalar *xx;
    PetscScalar *ix;
    PetscCall(VecGetArrayRead(x, &xx));
    PetscCall(VecGetArrayWrite(s->inner_x_, &ix));
    for (PetscInt k = 0; k < n; ++k) ix[perm[k]] = xx[k];
    PetscCall(VecRestoreArrayWrite(s->inner_x_, &ix));
    PetscCall(VecRestoreArrayRead(x, &xx));
    PetscCall(PCApply(s->inner_, s->inner_x_, s->inner_y_));
    const PetscScalar *iy;
    PetscScalar *yy;
    PetscCall(VecGetArrayRead(s->inner_y_, &iy));
    PetscCall(VecGetArrayWrite(y, &yy));
    for (PetscInt k = 0; k < n; ++k) yy[k] = iy[perm[k]];
    PetscCall(VecRestoreArrayWrite(y, &yy));
    PetscCall(VecRestoreArrayRead(s->inner_y_, &iy));
    PetscFunctionReturn(0);
  }
  if (!s->to_inner_) {
    PetscCall(PCApply(s->inner_, x, y));
    PetscFunctionReturn(0);
  }
  PetscCall(VecScatterBegin(s->to_inner_, x, s->inner_x_, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(s->to_inner_, x, s->inner_x_, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(PCApply(s->inner_, s->inner_x_, s->inner_y_));
  PetscCall(VecScatterBegin(s->to_inner_, s->inner_y_, y, INSERT_VALUES, SCATTER_REVERSE));
  PetscCall(VecScatterEnd(s->to_inner_, s->inner_y_, y, INSERT_VALUES, SCATTER_REVERSE));
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::residualFloor(PetscReal reference_norm, double operator_scale,
                                           PetscReal *floor) {
  PetscFunctionBeginUser;
  PetscReal rtol, atol;
  PetscCall(KSPGetTolerances(ksp_, &rtol, &atol, nullptr, nullptr));
  if (user_atol_ < 0) user_atol_ = atol; // solve() overwrites the KSP's atol with the floor
  if (operator_scale <= 0 && op_norm_ < 0 && reference_norm > 0) {
    if (op_norm_local_ >= 0)
      PetscCallMPI(MPI_Allreduce(&op_norm_local_, &op_norm_, 1, MPIU_REAL, MPI_MAX,
                                 PetscObjectComm(reinterpret_cast<PetscObject>(op_))));
    else
      PetscCall(MatNorm(op_, NORM_INFINITY, &op_norm_));
  }
  const PetscReal scale =
      reference_norm > 0 ? (operator_scale > 0 ? operator_scale : op_norm_) * reference_norm : 0.0;
  *floor = std::max(user_atol_, rtol * scale);
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::residualFloor(Vec reference, double operator_scale, PetscReal *floor) {
  PetscFunctionBeginUser;
  PetscReal x_norm = 0.0;
  if (reference) PetscCall(VecNorm(reference, NORM_2, &x_norm));
  PetscCall(residualFloor(x_norm, operator_scale, floor));
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::solve(Vec b, Vec x, Vec reference, const char *system, long long step,
                                   SolveReport *report, double operator_scale) {
  PetscFunctionBeginUser;
  // A relative tolerance on |b| alone cannot be met where b is round-off (a fluid at rest): the
  // residual is also accepted below rtol |A|_inf |x_ref|, x_ref the size of the solution (the current
  // pressure or velocity). |A x_ref| would not do: a near-constant pressure lies in the null space.
  PetscReal rtol, atol, dtol, floor;
  PetscInt maxits;
  PetscCall(KSPGetTolerances(ksp_, &rtol, &atol, &dtol, &maxits));
  PetscCall(residualFloor(reference, operator_scale, &floor));
  PetscCall(KSPSetTolerances(ksp_, rtol, floor, dtol, maxits));
  // The discrete source is made consistent by construction; removing the constant is only a guard.
  if (null_space_) PetscCall(MatNullSpaceRemove(null_space_, b));
  PetscCall(VecNorm(b, NORM_2, &report->rhs_norm));
  // A reused preconditioner can stop fitting from one step to the next (a granular material whose
  // viscosity leaves the cap changes its matrix by orders of magnitude): such a solve gets a few times
  // the fresh iteration count, and when it fails the preconditioner is rebuilt for this operator and
  // the solve repeated from the same initial guess.
  const bool reused = shell_ && !rebuilt_ && fresh_its_ >= 0;
  PetscInt failed_its = 0; // of a reused preconditioner's attempt that was redone
  Vec guess = nullptr;
  if (reused) {
    PetscCall(VecDuplicate(x, &guess));
    PetscCall(VecCopy(x, guess));
    const PetscInt reused_its = std::min(maxits, std::max<PetscInt>(30, 4 * fresh_its_));
    PetscCall(KSPSetTolerances(ksp_, rtol, floor, dtol, reused_its));
  }
  PetscCall(KSPSolve(ksp_, b, x));
  PetscCall(KSPGetConvergedReason(ksp_, &report->reason));
  if (reused) {
    PetscCall(KSPSetTolerances(ksp_, rtol, floor, dtol, maxits));
    if (report->reason <= 0) {
      PetscCall(KSPGetIterationNumber(ksp_, &failed_its));
      // a matrix that changes so fast that a hierarchy one step old fails (a granular material's
      // viscosity leaving or reaching its cap) would fail the next reuse too: at dx 5 mm in the 3D flume
      // nearly every reuse did, which made the viscous solve 2.3 times as slow as a new hierarchy every
      // step (docs/performance.md "Session 13"). So reuse pauses, for as many operators as one serves
      // and twice as long after each further failure in a row (at most 64 times).
      backoff_ = reuse_max_ << std::min<PetscInt>(failed_reuses_, 6);
      ++failed_reuses_;
      PetscCall(buildInner(op_));
      inner_uses_ = 1;
      op_its_ = 0;
      rebuilt_ = true;
      PetscCall(VecCopy(guess, x));
      PetscCall(KSPSolve(ksp_, b, x));
      PetscCall(KSPGetConvergedReason(ksp_, &report->reason));
    } else {
      failed_reuses_ = 0;
    }
    PetscCall(VecDestroy(&guess));
  }
  // the constant of a pure-Neumann pressure is arbitrary: fix it (mean zero), or it wanders from step
  // to step through the warm start
  if (null_space_) PetscCall(MatNullSpaceRemove(null_space_, x));
  PetscCall(KSPGetIterationNumber(ksp_, &report->iterations));
  op_its_ = std::max(op_its_, report->iterations); // the growth rule judges the last attempt
  report->iterations += failed_its;
  PetscCall(KSPGetResidualNorm(ksp_, &report->residual));
  PetscReal xnorm;
  PetscCall(VecNorm(x, NORM_2, &xnorm));
  PetscCheck(report->reason > 0 && std::isfinite(xnorm), PetscObjectComm(reinterpret_cast<PetscObject>(ksp_)),
             kSolveFailed,
             "step %lld: the %s solve failed: %s after %d iterations, residual %g (right-hand side %g); "
             "the last good output is intact. Try a smaller -dt, or other -%s_ksp_* / -%s_pc_* options",
             step, system, KSPConvergedReasons[report->reason], static_cast<int>(report->iterations),
             static_cast<double>(report->residual), static_cast<double>(report->rhs_norm), system, system);
  PetscFunctionReturn(0);
}

PetscErrorCode LinearSolver::solveJacobiBlock(const std::vector<Vec> &b, const std::vector<Vec> &x,
                                              const std::vector<Vec> &reference, const char *system,
                                              long long step, std::vector<SolveReport> *reports,
                                              double operator_scale, const std::vector<Vec> *diagonal_shift) {
  PetscFunctionBeginUser;
  PetscCheck(jacobi_, PetscObjectComm(reinterpret_cast<PetscObject>(ksp_)), PETSC_ERR_ORDER,
             "solveJacobiBlock: the operator did not get Jacobi through the margin rule");
  PetscReal rtol, atol, dtol;
  PetscInt maxits;
  PetscCall(KSPGetTolerances(ksp_, &rtol, &atol, &dtol, &maxits));
  // the absolute floor of solve(), column by column
  std::vector<PetscReal> floor(b.size());
  for (std::size_t c = 0; c < b.size(); ++c)
    PetscCall(residualFloor(reference[c], operator_scale, &floor[c]));
  BlockCgResult result;
  if (block_ssor_)
    PetscCall(blockSsorCg(op_, b, x, rtol, floor, maxits, &result, diagonal_shift, &ssor_workspace_,
                          block_ssor_omega_ > 0 ? block_ssor_omega_ : ssorRelaxation(margin_)));
  else
    PetscCall(blockJacobiCg(op_, b, x, rtol, floor, maxits, &result, diagonal_shift));
  reports->assign(b.size(), SolveReport{});
  bool finite = true;
  for (std::size_t c = 0; c < b.size(); ++c) {
    SolveReport &r = (*reports)[c];
    r.iterations = result.iterations[c];
    r.residual = result.residual[c];
    r.rhs_norm = result.rhs_norm[c];
    r.reason = result.converged ? KSP_CONVERGED_RTOL
                                : (result.breakdown ? KSP_DIVERGED_INDEFINITE_MAT : KSP_DIVERGED_ITS);
    op_its_ = std::max(op_its_, r.iterations);
    PetscReal xnorm;
    PetscCall(VecNorm(x[c], NORM_2, &xnorm));
    finite = finite && std::isfinite(xnorm);
  }
  // the column that failed: the one still iterating when the block stopped (the most iterations; a
  // column met at the start has residual = |b| and must not be named)
  const SolveReport &worst =
      *std::max_element(reports->begin(), reports->end(), [](const SolveReport &p, const SolveReport &q) {
        if (p.iterations != q.iterations) return p.iterations < q.iterations;
        return p.residual * q.rhs_norm < q.residual * p.rhs_norm;
      });
  PetscCheck(result.converged && finite, PetscObjectComm(reinterpret_cast<PetscObject>(ksp_)), kSolveFailed,
             "step %lld: the %s solve failed: %s after %d iterations (block %s-CG), residual %g "
             "(right-hand side %g); the last good output is intact. Try a smaller -dt, -%s_jacobi_margin 0 "
             "(BoomerAMG) or other -%s_ksp_* options",
             step, system, KSPConvergedReasons[worst.reason], static_cast<int>(worst.iterations),
             block_ssor_ ? "SSOR" : "Jacobi", static_cast<double>(worst.residual),
             static_cast<double>(worst.rhs_norm), system, system);
  PetscFunctionReturn(0);
}

} // namespace granular_isph
