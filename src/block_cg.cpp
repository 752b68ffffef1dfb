#include "granular_isph/block_cg.hpp"

#include "block_cg_parts.hpp"

#include <algorithm>
#include <cmath>

namespace granular_isph {

namespace block_cg {
const Events &events() {
  static Events e = [] {
    Events v;
    PetscClassId id;
    PetscClassIdRegister("granular_isph block CG", &id);
    PetscLogEventRegister("BlockJacobiCG", id, &v.solve);
    PetscLogEventRegister("BlockSsorCG", id, &v.ssor_solve);
    PetscLogEventRegister("BlockMatMult", id, &v.product);
    PetscLogEventRegister("BlockSsorApply", id, &v.ssor_apply);
    PetscLogEventRegister("BlockSsorSetUp", id, &v.ssor_setup);
    return v;
  }();
  return e;
}

PetscErrorCode interleave(const std::vector<Vec> &x, Vec X, bool into) {
  PetscFunctionBeginUser;
  const PetscInt k = static_cast<PetscInt>(x.size());
  PetscScalar *XX;
  PetscCall(VecGetArray(X, &XX));
  for (PetscInt c = 0; c < k; ++c) {
    PetscInt n;
    PetscScalar *xx;
    PetscCall(VecGetLocalSize(x[c], &n));
    PetscCall(VecGetArray(x[c], &xx));
    for (PetscInt i = 0; i < n; ++i) {
      if (into)
        XX[k * i + c] = xx[i];
      else
        xx[i] = XX[k * i + c];
    }
    PetscCall(VecRestoreArray(x[c], &xx));
  }
  PetscCall(VecRestoreArray(X, &XX));
  PetscFunctionReturn(0);
}

} // namespace block_cg

namespace {
using block_cg::events;
using block_cg::interleave;

// Column c's diagonal a_ii + s_c[i], interleaved (diag[k i + c]); shift (interleaved, empty without
// diagonal_shift) as given.
PetscErrorCode columnDiagonals(Mat A, PetscInt k, const std::vector<Vec> *diagonal_shift,
                               std::vector<PetscReal> *shift, std::vector<PetscReal> *diag) {
  PetscFunctionBeginUser;
  PetscInt n;
  PetscCall(MatGetLocalSize(A, &n, nullptr));
  shift->clear();
  if (diagonal_shift) {
    shift->resize(k * n);
    for (PetscInt c = 0; c < k; ++c) {
      const PetscScalar *ss;
      PetscCall(VecGetArrayRead((*diagonal_shift)[c], &ss));
      for (PetscInt i = 0; i < n; ++i) (*shift)[k * i + c] = ss[i];
      PetscCall(VecRestoreArrayRead((*diagonal_shift)[c], &ss));
    }
  }
  Vec D;
  PetscCall(MatCreateVecs(A, &D, nullptr));
  PetscCall(MatGetDiagonal(A, D));
  const PetscScalar *d;
  PetscCall(VecGetArrayRead(D, &d));
  diag->resize(k * n);
  for (PetscInt i = 0; i < n; ++i)
    for (PetscInt c = 0; c < k; ++c) (*diag)[k * i + c] = d[i] + (shift->empty() ? 0.0 : (*shift)[k * i + c]);
  PetscCall(VecRestoreArrayRead(D, &d));
  PetscCall(VecDestroy(&D));
  PetscFunctionReturn(0);
}
// y = B x + shift .* x (shift interleaved like x; empty: none)
PetscErrorCode blockProduct(Mat B, const std::vector<PetscReal> &shift, Vec x, Vec y) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(events().product, B, 0, 0, 0));
  PetscCall(MatMult(B, x, y));
  if (!shift.empty()) {
    const PetscScalar *xx;
    PetscScalar *yy;
    PetscCall(VecGetArrayRead(x, &xx));
    PetscCall(VecGetArray(y, &yy));
    for (std::size_t e = 0; e < shift.size(); ++e) yy[e] += shift[e] * xx[e];
    PetscCall(VecRestoreArray(y, &yy));
    PetscCall(VecRestoreArrayRead(x, &xx));
  }
  PetscCall(PetscLogEventEnd(events().product, B, 0, 0, 0));
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode blockJacobiCg(Mat A, const std::vector<Vec> &b, const std::vector<Vec> &x, PetscReal rtol,
                             const std::vector<PetscReal> &atol, PetscInt max_it, BlockCgResult *result,
                             const std::vector<Vec> *diagonal_shift) {
  PetscFunctionBeginUser;
  const PetscInt k = static_cast<PetscInt>(b.size());
  PetscCheck(k >= 1 && k <= 3 && x.size() == b.size() && atol.size() == b.size() &&
                 (!diagonal_shift || diagonal_shift->size() == b.size()),
             PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ,
             "blockJacobiCg: 1 to 3 columns, as many b, x, atol and shifts");
  PetscCall(PetscLogEventBegin(events().solve, A, 0, 0, 0));
  MPI_Comm comm = PetscObjectComm(reinterpret_cast<PetscObject>(A));
  PetscInt n;
  PetscCall(MatGetLocalSize(A, &n, nullptr));
  Mat B;
  PetscCall(MatCreateMAIJ(A, k, &B));
  Vec X, R, P, Q;
  PetscCall(MatCreateVecs(B, &X, &R));
  PetscCall(VecDuplicate(X, &P));
  PetscCall(VecDuplicate(X, &Q));
  // per column (interleaved): the shift and the inverse of the column's own diagonal
  std::vector<PetscReal> shift, inv_diag;
  PetscCall(columnDiagonals(A, k, diagonal_shift, &shift, &inv_diag));
  for (PetscReal &d : inv_diag) d = d != 0 ? 1.0 / d : 1.0;

  result->iterations.assign(k, 0);
  result->residual.assign(k, 0.0);
  result->rhs_norm.assign(k, 0.0);
  result->converged = false;
  result->breakdown = false;

  // r = b - A x, p = z = D^-1 r; sums[c] = |b_c|^2, sums[k + c] = |r_c|^2, sums[2k + c] = r_c . z_c
  PetscCall(interleave(x, X, true));
  PetscCall(interleave(b, R, true));
  PetscCall(blockProduct(B, shift, X, Q));
  std::vector<PetscReal> sums(3 * k, 0.0), rz(k);
  PetscScalar *xx, *rr, *pp, *qq;
  PetscCall(VecGetArray(R, &rr));
  PetscCall(VecGetArray(P, &pp));
  PetscCall(VecGetArray(Q, &qq));
  for (PetscInt i = 0; i < n; ++i)
    for (PetscInt c = 0; c < k; ++c) {
      const PetscInt e = k * i + c;
      sums[c] += rr[e] * rr[e];
      rr[e] -= qq[e];
      pp[e] = inv_diag[e] * rr[e];
      sums[k + c] += rr[e] * rr[e];
      sums[2 * k + c] += rr[e] * pp[e];
    }
  PetscCall(VecRestoreArray(Q, &qq));
  PetscCall(VecRestoreArray(P, &pp));
  PetscCall(VecRestoreArray(R, &rr));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, sums.data(), 3 * k, MPIU_REAL, MPI_SUM, comm));
  std::vector<char> active(k);
  std::vector<PetscReal> limit(k);
  for (PetscInt c = 0; c < k; ++c) {
    result->rhs_norm[c] = std::sqrt(sums[c]);
    result->residual[c] = std::sqrt(sums[k + c]);
    rz[c] = sums[2 * k + c];
    limit[c] = std::max(rtol * result->rhs_norm[c], atol[c]);
    active[c] = !(result->residual[c] <= limit[c]);
  }

  for (PetscInt it = 0; std::any_of(active.begin(), active.end(), [](char a) { return a; }); ++it) {
    if (it >= max_it) break;
    PetscCall(blockProduct(B, shift, P, Q));
    std::vector<PetscReal> pq(k, 0.0);
    PetscCall(VecGetArray(P, &pp));
    PetscCall(VecGetArray(Q, &qq));
    for (PetscInt i = 0; i < n; ++i)
      for (PetscInt c = 0; c < k; ++c) pq[c] += pp[k * i + c] * qq[k * i + c];
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, pq.data(), k, MPIU_REAL, MPI_SUM, comm));
    std::vector<PetscReal> alpha(k, 0.0);
    for (PetscInt c = 0; c < k; ++c) {
      if (!active[c]) continue;
      if (!(pq[c] > 0) || !std::isfinite(pq[c])) result->breakdown = true;
      alpha[c] = rz[c] / pq[c];
    }
    if (result->breakdown) {
      PetscCall(VecRestoreArray(Q, &qq));
      PetscCall(VecRestoreArray(P, &pp));
      break;
    }
    // x += alpha p, r -= alpha q (inactive columns: alpha 0, unchanged), then |r|^2 and r . D^-1 r
    std::vector<PetscReal> next(2 * k, 0.0);
    PetscCall(VecGetArray(X, &xx));
    PetscCall(VecGetArray(R, &rr));
    for (PetscInt i = 0; i < n; ++i)
      for (PetscInt c = 0; c < k; ++c) {
        const PetscInt e = k * i + c;
        xx[e] += alpha[c] * pp[e];
        rr[e] -= alpha[c] * qq[e];
        next[c] += rr[e] * rr[e];
        next[k + c] += inv_diag[e] * rr[e] * rr[e];
      }
    PetscCall(VecRestoreArray(X, &xx));
    PetscCall(VecRestoreArray(Q, &qq));
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, next.data(), 2 * k, MPIU_REAL, MPI_SUM, comm));
    std::vector<PetscReal> beta(k, 0.0);
    for (PetscInt c = 0; c < k; ++c) {
      if (!active[c]) continue;
      ++result->iterations[c];
      result->residual[c] = std::sqrt(next[c]);
      if (!std::isfinite(result->residual[c])) result->breakdown = true;
      beta[c] = next[k + c] / rz[c];
      rz[c] = next[k + c];
      active[c] = !(result->residual[c] <= limit[c]);
    }
    // p = D^-1 r + beta p for the columns still iterating
    for (PetscInt i = 0; i < n; ++i)
      for (PetscInt c = 0; c < k; ++c)
        if (active[c]) pp[k * i + c] = inv_diag[k * i + c] * rr[k * i + c] + beta[c] * pp[k * i + c];
    PetscCall(VecRestoreArray(R, &rr));
    PetscCall(VecRestoreArray(P, &pp));
    if (result->breakdown) break;
  }
  result->converged =
      !result->breakdown && std::none_of(active.begin(), active.end(), [](char a) { return a; });
  PetscCall(interleave(x, X, false));
  for (Vec *v : {&X, &R, &P, &Q}) PetscCall(VecDestroy(v));
  PetscCall(MatDestroy(&B));
  PetscCall(PetscLogEventEnd(events().solve, A, 0, 0, 0));
  PetscFunctionReturn(0);
}

} // namespace granular_isph
