#pragma once
// Distributed sparse systems assembled row by row from the particle pair list, and the KSP that
// solves them. Parallel machinery only: callers provide the rows (global column, value).
//
// A matrix is created for each step (the pattern follows the particles) with exact preallocation, so
// assembly never mallocs; the KSP is created once with its options prefix and reused.
#include "granular_isph/config.hpp"

#include "granular_isph/block_cg.hpp"

#include <petscksp.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace granular_isph {

// Rows of this rank in the split CSR form PETSc takes (MatCreateMPIAIJWithSplitArrays): the diagonal
// block holds the columns in [first, end) of setColumnRange (stored as column - first), the off-diagonal
// block every other column (global). add() appends to the open row (at the end of the diagonal block);
// endRow sorts it in place, merges repeated columns and moves the columns outside the range to the
// off-diagonal block, so the rows reach PETSc without a copy.
// Two properties of this rank's rows, gathered by endRow while a row is in cache (the matrix need not be
// read again for them), in the order PETSc's MatNorm and dominanceMargin sum: the diagonal block's
// entries, then the off-diagonal block's.
struct RowStats {
  PetscReal max_abs_row_sum = 0.0;       // |A|_inf of these rows
  PetscReal min_margin = PETSC_MAX_REAL; // min (a_ii - sum_{j != i} |a_ij|) / a_ii, -1 where a_ii <= 0
};

// An allocator whose resize leaves new elements uninitialised: the row writers open room for a row's
// entries and write them (openEntries), and zeroing that room first was one more pass over the rows.
template <class T>
struct UninitialisedAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitialisedAllocator<U>;
  };
  UninitialisedAllocator() = default;
  template <class U>
  UninitialisedAllocator(const UninitialisedAllocator<U> &) {}
  template <class U>
  void construct(U *p) {
    ::new (static_cast<void *>(p)) U;
  }
  template <class U, class... A>
  void construct(U *p, A &&...args) {
    ::new (static_cast<void *>(p)) U(std::forward<A>(args)...);
  }
};
template <class T>
using CsrVector = std::vector<T, UninitialisedAllocator<T>>;

struct RowBuffer {
  CsrVector<PetscInt> di{0}, dj, oi{0}, oj;
  CsrVector<PetscScalar> da, oa;
  // Columns of this rank's rows (the diagonal block); by default all columns, first = 0.
  void setColumnRange(PetscInt first, PetscInt end) {
    first_ = first;
    end_ = end;
  }
  PetscInt firstColumn() const { return first_; }
  PetscInt endColumn() const { return end_; }
  void clear() {
    di.assign(1, 0);
    oi.assign(1, 0);
    dj.clear();
    oj.clear();
    da.clear();
    oa.clear();
    stats_ = RowStats{};
  }
  void add(PetscInt col, PetscScalar v) {
    dj.push_back(col);
    da.push_back(v);
  }
  // Room for up to n entries of the open row, written through the returned pointers, of which
  // keepEntries(n, count) then keeps the first count: a writer's loop without the calls push_back may
  // make, whose sums the compiler can then keep in registers.
  PetscInt *openEntries(std::size_t n, PetscScalar **values) {
    const std::size_t at = dj.size();
    dj.resize(at + n);
    da.resize(at + n);
    *values = da.data() + at;
    return dj.data() + at;
  }
  void keepEntries(std::size_t n, std::size_t count) {
    dj.resize(dj.size() - n + count);
    da.resize(da.size() - n + count);
  }
  // Closes the current row: sorts it by column and merges repeated columns (periodic images can
  // repeat one).
  void endRow();
  // Room for `rows` rows of about `entries` off-diagonal entries in total, and their diagonals (avoids
  // regrowth during assembly).
  void reserve(std::size_t rows, std::size_t entries) {
    di.reserve(rows + 1);
    oi.reserve(rows + 1);
    dj.reserve(entries + rows);
    da.reserve(entries + rows);
  }
  PetscInt numRows() const { return static_cast<PetscInt>(di.size()) - 1; }
  // of the rows closed since clear(); valid for the matrix when assembleMatrix takes the arrays as they
  // are (column range = the rank's rows)
  const RowStats &stats() const { return stats_; }
  // Row k as (global column, value), ascending.
  void row(PetscInt k, std::vector<PetscInt> *cols, std::vector<PetscScalar> *vals) const;

private:
  // at most this many descents: endRow sorts by insertion (nearly sorted rows), else by std::sort
  static constexpr std::size_t kFewDescents = 16;
  PetscInt first_ = 0, end_ = PETSC_MAX_INT;
  RowStats stats_;
  // endRow's sort buffers, kept to avoid mallocs (columns are non-negative 32-bit PetscInt)
  std::vector<std::uint64_t> scratch_;
  std::vector<PetscScalar> values_;
};

// One row of a RowBuffer written in the order its columns come (the neighbour list's: ascending for
// this rank's columns), with the diagonal, whose value a writer knows only after its pair loop, given
// its slot before the first larger column: a row without ghost columns reaches endRow sorted, and
// endRow moves nothing. Writes through openEntries' pointers (no push_back in the writer's loop).
class OrderedRow {
public:
  // room: the most off-diagonal entries the row can have; diagonal_column: the row's own column
  OrderedRow(RowBuffer *rows, std::size_t room, PetscInt diagonal_column)
      : rows_(rows), room_(room + 1), own_(diagonal_column) {
    columns_ = rows->openEntries(room_, &values_);
  }
  void add(PetscInt column, PetscScalar value) {
    if (diagonal_at_ == room_ && column > own_) placeDiagonal();
    columns_[entries_] = column;
    values_[entries_++] = value;
  }
  // Sets the diagonal and closes the row (RowBuffer::endRow).
  void close(PetscScalar diagonal) {
    if (diagonal_at_ == room_) placeDiagonal();
    values_[diagonal_at_] = diagonal;
    rows_->keepEntries(room_, entries_);
    rows_->endRow();
  }

private:
  void placeDiagonal() {
    columns_[entries_] = own_;
    diagonal_at_ = entries_++;
  }
  RowBuffer *rows_;
  std::size_t room_, entries_ = 0, diagonal_at_ = room_; // room_: not placed yet
  PetscInt own_;
  PetscInt *columns_ = nullptr;
  PetscScalar *values_ = nullptr;
};

// Creates an AIJ matrix of numRows() local rows from the rows (closed by endRow: sorted, unique
// columns). When the buffer's column range is this rank's row range, its arrays become the matrix's
// without a copy (the buffer is left empty); otherwise they are split again.
PetscErrorCode assembleMatrix(MPI_Comm comm, RowBuffer *rows, Mat *A);

// Refills the values of A, assembled by assembleMatrix from rows of the same pattern.
PetscErrorCode updateMatrixValues(const RowBuffer &rows, Mat A);

// The nearest-pair surrogate of A, to build a preconditioner from (KSPSetOperators(ksp, A, P)): the
// diagonal and every a_ij with |a_ij| >= threshold min(m_i, m_j), m_i the largest off-diagonal
// magnitude of row i; every dropped entry is added to the diagonal, so the row sums are A's. The
// test is symmetric in i and j, so P is symmetric when A is, an M-matrix when A is, and a constant null
// space of A (zero row sums) is P's too. On an SPH lattice with Wendland C2 and h = 1.5 dx the pair
// weights at dx, sqrt(2) dx, sqrt(3) dx, 2 dx are 1, 0.50, 0.26, 0.13 of the largest: threshold 0.4
// keeps the 19-point (3D) / 9-point (2D) stencil of the nearest and next-nearest pairs.
PetscErrorCode nearestPairMatrix(Mat A, double threshold, Mat *P);

// Smallest diagonal-dominance margin of A's rows, min_i (a_ii - sum_{j != i} |a_ij|) / a_ii (< 0: some
// row is not dominant).
PetscErrorCode dominanceMargin(Mat A, PetscReal *margin);

struct SolveReport {
  PetscInt iterations = 0; // all of them: with a reused preconditioner that failed, its attempt's too
  PetscReal residual = 0;  // final residual norm the KSP reports
  PetscReal rhs_norm = 0;
  KSPConvergedReason reason = KSP_CONVERGED_ITERATING;
};

// Default relative tolerance of the viscous system where a rheology makes the viscosity depend on the
// flow (-visc_ksp_rtol). The Poiseuille rtol sweep (docs/verification.md) shows no change of the error
// below 1e-6; 1e-8 keeps two decades of margin for the Picard residual measured with these solves.
constexpr PetscReal kNonlinearViscousRtol = 1e-8;
// Default -visc_ksp_rtol of a constant-viscosity (Newtonian) scene: that linear viscous step does not
// need the margin. Against rtol 1e-10 the 50k sloshing tank's velocities after 40 steps differ by at
// most 8.8e-6 of the largest speed with it, as with 1e-8 (8.7e-6: the pressure solve's tolerance sets
// that), while 1e-5 gives 4.2e-5; the 2D Poiseuille's steady error is the same to three digits at dt
// 1e-3, 1e-4 and 1e-5 s; the tank's viscous iterations fall by 28 % (docs/performance.md "Session 25").
// A rheology whose viscosity depends on the flow keeps kNonlinearViscousRtol: its Picard residual
// (-visc_picard_rtol, down to 1e-6 in the tests) is measured with these solves.
constexpr PetscReal kNewtonianViscousRtol = 1e-6;
// Default -ppe_ksp_rtol (1e-8 until session 30). From 1e-10 to 1e-6 the 2D and 3D dam breaks' fronts
// move by at most 0.15 % and their volumes by 0.013 points, in no order with the tolerance (a chaotic
// flow's spread), while the PPE needs 38-41 % fewer iterations than at 1e-8; what grows is the drift
// between two runs, a median of 1e-4 of the largest speed after 200 steps of the 50k tank
// (docs/theory.md 9.2 "The pressure solve's tolerance").
constexpr PetscReal kPressureRtol = 1e-6;

class LinearSolver {
public:
  LinearSolver() = default;
  LinearSolver(const LinearSolver &) = delete;
  LinearSolver &operator=(const LinearSolver &) = delete;
  ~LinearSolver();

  // Creates the KSP with the prefix, our defaults (type, PC, tolerances) and then the user's options.
  PetscErrorCode setUp(MPI_Comm comm, const std::string &prefix, KSPType type, PetscReal rtol);
  // What the preconditioner is built from (default: A itself).
  void setPcMatrix(PcMatrix kind, double threshold) {
    pc_matrix_ = kind;
    pc_matrix_threshold_ = threshold;
  }
  // margin > 0: an operator whose rows are all diagonally dominant by at least `margin`
  // (dominanceMargin) is preconditioned by Jacobi instead of BoomerAMG: Jacobi-CG then needs few
  // iterations and no set-up (solveJacobiBlock solves several right-hand sides of it together). Only
  // when the user gave no -<prefix>pc_type. The margin is measured for every operator.
  void setJacobiMargin(double margin) { jacobi_margin_ = margin; }
  // The preconditioner of solveJacobiBlock: SSOR (blockSsorCg, the default) or Jacobi (blockJacobiCg);
  // omega: SSOR's relaxation factor, 0 = ssorRelaxation of the operator's dominance margin.
  void setBlockSsor(bool ssor, double omega = 0.0) {
    block_ssor_ = ssor;
    block_ssor_omega_ = omega;
  }
  // Whether the last operator got Jacobi through the margin rule.
  bool usingJacobi() const { return jacobi_; }
  // max_operators > 1: a preconditioner, once built, serves up to that many successive operators (rows
  // renumbered from one to the next: setOperator's rows_before), and is rebuilt earlier when a solve
  // needs more than `growth` times the iterations it needed with the fresh preconditioner. The KSP's PC
  // is then a shell that permutes the vectors into the rows of the operator the preconditioner was
  // built for and applies it (the -<prefix>pc_* options configure that inner preconditioner). 1: a new
  // preconditioner for every operator. Not for an operator the Jacobi margin rule gave Jacobi.
  void setReuse(PetscInt max_operators, double growth) {
    reuse_max_ = max_operators;
    reuse_growth_ = growth;
  }
  // The next setOperator builds a fresh preconditioner whatever the reuse rule says (a step retried
  // after a failed solve: its rows are numbered like the failed attempt's, not like rows_before says).
  void discardPreconditioner() { discard_ = true; }
  // Lets go of the current operator: the KSP's references to it and to a surrogate built from it are
  // dropped (a reused preconditioner is kept) and the caller's, *A, is destroyed, so that its memory
  // can serve the assembly of the next one; the next setOperator must come before a solve.
  PetscErrorCode releaseOperator(Mat *A);
  // Sets a new operator (the preconditioner is rebuilt once for it, or reused: setReuse). rows_before:
  // for every local row, the global row it had in the operator of the previous call (< 0: none);
  // null: unknown (the preconditioner is rebuilt).
  // stats: those of A's local rows (RowBuffer::stats), so that A is not read again for its dominance
  // margin and norm; null: they are computed from A.
  PetscErrorCode setOperator(Mat A, bool constant_null_space,
                             const std::vector<PetscInt> *rows_before = nullptr,
                             const RowStats *stats = nullptr);
  // Whether the last setOperator built a new preconditioner (always true without reuse).
  bool rebuiltPreconditioner() const { return rebuilt_; }
  // The absolute residual a solve accepts for a solution of size |reference| (see solve): rtol s
  // |reference|, or the user's -<prefix>ksp_atol when larger. Collective; the norm form takes the global
  // norm of the reference (a reference of several vectors: the root of their summed squares).
  PetscErrorCode residualFloor(Vec reference, double operator_scale, PetscReal *floor);
  PetscErrorCode residualFloor(PetscReal reference_norm, double operator_scale, PetscReal *floor);
  // Solves with x as the initial guess; stops with an error naming `system` and `step` when the KSP
  // diverges or the solution is not finite. `reference` (may be null): a vector of the solution's
  // size; it sets an absolute residual floor rtol s |reference|, s = operator_scale when > 0 (the size of
  // A x for a smooth x), else |A|_inf.
  PetscErrorCode solve(Vec b, Vec x, Vec reference, const char *system, long long step, SolveReport *report,
                       double operator_scale = -1.0);
  // For an operator the margin rule gave Jacobi (usingJacobi()): solves A x_c = b_c for every column
  // together (blockSsorCg or blockJacobiCg: one pass over A per iteration for all columns), each column to
  // the test solve() would apply to it alone (reference[c], operator_scale). No null space. diagonal_shift
  // (may be null, else one vector a column): column c's operator is A + diag(diagonal_shift[c]).
  PetscErrorCode solveJacobiBlock(const std::vector<Vec> &b, const std::vector<Vec> &x,
                                  const std::vector<Vec> &reference, const char *system, long long step,
                                  std::vector<SolveReport> *reports, double operator_scale,
                                  const std::vector<Vec> *diagonal_shift = nullptr);
  KSP ksp() const { return ksp_; }

private:
  bool reusing() const { return reuse_max_ > 1 && !jacobi_; }
  PetscErrorCode setReusedOperator(Mat A, const std::vector<PetscInt> *rows_before);
  PetscErrorCode buildInner(Mat A);
  PetscErrorCode mapRows(Mat A, const std::vector<PetscInt> &rows_before, bool *mapped);
  PetscErrorCode destroyInner();
  static PetscErrorCode applyReused(PC pc, Vec x, Vec y);

  KSP ksp_ = nullptr;
  MatNullSpace null_space_ = nullptr;
  PetscInt local_rows_ = -1, global_rows_ = -1;
  Mat op_ = nullptr;
  PetscReal op_norm_ = -1.0;
  PetscReal op_norm_local_ = -1.0; // this rank's part of |A|_inf from the rows, < 0: unknown
  Mat pc_mat_ = nullptr;           // the nearest-pair surrogate, when used
  PcMatrix pc_matrix_ = PcMatrix::Full;
  double pc_matrix_threshold_ = 0.4;
  double jacobi_margin_ = 0.0;
  double margin_ = 0.0; // the dominance margin of the last operator (when the rule measured it)
  double block_ssor_omega_ = 0.0;
  bool jacobi_ = false; // the PC is Jacobi through the margin rule (else the configured one)
  bool block_ssor_ = true;
  BlockSsorWorkspace ssor_workspace_;
  PetscBool user_pc_type_ = PETSC_FALSE;
  PetscReal user_atol_ = -1.0;
  bool rebuilt_ = true;
  bool discard_ = false; // discardPreconditioner was called
  // preconditioner reuse (setReuse)
  PetscInt reuse_max_ = 1;
  double reuse_growth_ = 1.5;
  std::string prefix_;
  bool shell_ = false;                        // the KSP's PC is the permuting shell
  PC inner_ = nullptr;                        // the preconditioner built for an earlier operator
  Vec inner_x_ = nullptr, inner_y_ = nullptr; // vectors in the rows of that operator
  Vec inner_rows_ = nullptr;         // layout of the current operator: each row's row in inner_'s operator
  VecScatter to_inner_ = nullptr;    // current rows -> inner_'s rows (null: local_perm_ or the same rows)
  std::vector<PetscInt> local_perm_; // when all inner rows are local: inner local index of each row
  PetscInt inner_uses_ = 0;          // operators inner_ has served
  PetscInt backoff_ = 0;             // operators still to get their own preconditioner after a failed reuse
  PetscInt failed_reuses_ = 0;       // reuses in a row that failed (each doubles the next pause)
  PetscInt inner_global_ = -1;       // global rows of inner_'s operator
  PetscInt fresh_its_ = -1;          // most iterations of a solve with the fresh inner_
  PetscInt op_its_ = 0;              // most iterations of a solve with the current operator
};

} // namespace granular_isph
