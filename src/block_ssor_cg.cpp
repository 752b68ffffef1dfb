// Block CG with the SSOR preconditioner of each rank's diagonal block, applied by Eisenstat's trick
// (Eisenstat 1981, "Efficient implementation of a class of preconditioned conjugate gradient methods",
// SIAM J. Sci. Stat. Comput. 2(1)): with A = L + D + U + A_o (A_o: the columns of other ranks),
// D' = D / omega and C = (D' + L) D^-1/2 (the SSOR matrix up to a factor, which CG does not see), CG
// runs on C^-1 A C^-T, whose product is
//   t = (D' + U)^-1 D^1/2 p,   z = (D' + L)^-1 (D^1/2 p + (D - 2 D') t + A_o t),
//   C^-1 A C^-T p = D^1/2 (t + z):
// one backward sweep over U and one forward sweep over L, together one pass over A, where the plain
// SSOR-preconditioned CG needs a product and two sweeps. The columns are interleaved as in the Jacobi
// version (block_cg.cpp), so each pass serves all of them.
#include "granular_isph/block_cg.hpp"

#include "block_cg_parts.hpp"
#include "granular_isph/rank_colouring.hpp"

#include <algorithm>
#include <cmath>

namespace granular_isph {

namespace {
using block_cg::events;
using block_cg::interleave;

// This rank's rows of A as the sweeps read them, in the sweep order. Across ranks the order is that of
// the rank colours (rank_colouring.hpp): the interface rows (those with off-rank columns) of colour 0,
// then every rank's interior rows, then the interface rows of colour 1, 2, ... So the SSOR is that of
// the whole matrix in one global order, not of each rank's block alone: a block split leaves the
// interface rows with Jacobi's coupling across it, and on two ranks the block SSOR needed 1.5 times
// the iterations of one rank (docs/performance.md, "SSOR across ranks"). A colour's interface rows
// wait for the lower colours' (forward sweep) or the higher colours' (backward sweep); the interior
// rows fill that wait, which on two colours removes it: rank 0 sweeps its interface rows first and
// sends them while both ranks sweep their interior rows, then rank 1 sweeps its interface rows (and
// the reverse in the backward sweep). One ghost exchange a sweep per colour boundary.
//
// The strictly lower part (in that order) of the diagonal block is copied into its own CSR arrays,
// row k of the copy being local row order[k] (local columns, ascending), which serves both sweeps
// because the block is symmetric (U = L^T). The copy is what makes a sweep cost half a pass: a sweep
// over the full rows that skips their other half streams nearly all of them from memory (measured:
// the two sweeps then took 1.9 times a product with A). The interface rows' off-rank entries are
// split by the colour of the column's owner: `before` (lower colour: in L, read by the forward sweep)
// and `after` (higher: in U, the backward sweep). The scatter gathers the ghosts' values of an
// interleaved vector; with the full off-rank block it also serves the product with A.
struct OffRankPart {
  std::vector<PetscInt> i{0}, j; // row q: the interface row order[interface_begin + q]; j: ghost index
  std::vector<PetscScalar> a;
};

struct LocalRows {
  explicit LocalRows(BlockSsorWorkspace *ws)
      : li(ws->li), lj(ws->lj), la(ws->la), diagonal(ws->diagonal), order(ws->order), position(ws->position) {
  }
  Mat diagonal_block = nullptr, off_block = nullptr;
  PetscInt n = 0, ghosts = 0;
  // the positions in the sweep order of the interface rows and of the interior rows: on colour 0
  // [interface, interior], on the others [interior, interface]
  PetscInt interface_begin = 0, interface_end = 0, interior_begin = 0, interior_end = 0;
  std::vector<PetscInt> &li, &lj;
  std::vector<PetscScalar> &la, &diagonal; // diagonal: a_ii (0 where a row has none)
  std::vector<PetscInt> &order, &position; // position[order[k]] = k
  OffRankPart before, after;
  RankColours colours;
  const PetscInt *oia = nullptr, *oja = nullptr;
  const PetscScalar *oa = nullptr;
  VecScatter scatter = nullptr; // collective on every rank whenever there is more than one
  Vec ghost = nullptr;

  // interleaved: a vector of the layout whose ghost values the scatter gathers
  PetscErrorCode setUp(Mat A, PetscInt k, Vec interleaved) {
    PetscFunctionBeginUser;
    MPI_Comm comm = PetscObjectComm(reinterpret_cast<PetscObject>(A));
    int size;
    PetscCallMPI(MPI_Comm_size(comm, &size));
    PetscBool mpi = PETSC_FALSE;
    PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(A), MATMPIAIJ, &mpi));
    const PetscInt *garray = nullptr;
    if (mpi) {
      PetscCall(MatMPIAIJGetSeqAIJ(A, &diagonal_block, &off_block, &garray));
    } else {
      PetscBool seq = PETSC_FALSE;
      PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(A), MATSEQAIJ, &seq));
      PetscCheck(seq, comm, PETSC_ERR_SUP, "blockSsorCg: an AIJ matrix is needed");
      diagonal_block = A;
    }
    PetscBool done = PETSC_FALSE;
    if (off_block) {
      PetscInt rows;
      PetscCall(MatGetSize(off_block, &rows, &ghosts));
    }
    PetscCall(MatGetLocalSize(A, &n, nullptr));
    if (ghosts > 0) {
      PetscInt m;
      PetscCall(MatGetRowIJ(off_block, 0, PETSC_FALSE, PETSC_FALSE, &m, &oia, &oja, &done));
      PetscCheck(done && m == n, PETSC_COMM_SELF, PETSC_ERR_SUP,
                 "blockSsorCg: no CSR access to the off-diagonal block");
      PetscCall(MatSeqAIJGetArrayRead(off_block, &oa));
    }
    if (mpi && size > 1) {
      IS from;
      PetscCall(ISCreateBlock(PETSC_COMM_SELF, k, ghosts, garray, PETSC_COPY_VALUES, &from));
      PetscCall(VecCreateSeq(PETSC_COMM_SELF, k * ghosts, &ghost));
      PetscCall(VecScatterCreate(interleaved, from, ghost, nullptr, &scatter));
      PetscCall(ISDestroy(&from));
      PetscCall(colourByOwner(A, garray));
    }
    sweepOrder();
    PetscCall(copyLowerPart());
    splitOffRankEntries();
    PetscFunctionReturn(0);
  }

  PetscErrorCode destroy() {
    PetscFunctionBeginUser;
    PetscBool done;
    if (oa) PetscCall(MatSeqAIJRestoreArrayRead(off_block, &oa));
    if (oia) {
      PetscInt m;
      PetscCall(MatRestoreRowIJ(off_block, 0, PETSC_FALSE, PETSC_FALSE, &m, &oia, &oja, &done));
    }
    PetscCall(VecScatterDestroy(&scatter));
    PetscCall(VecDestroy(&ghost));
    PetscFunctionReturn(0);
  }

  bool interfaceRow(PetscInt i) const { return oia && oia[i] < oia[i + 1]; }
  bool natural() const { return interface_begin == interface_end; } // no interface row: order[k] = k

  // the ghosts' current values of the interleaved vector v into `ghost` (collective; Begin sends this
  // rank's values as they are then)
  PetscErrorCode gatherBegin(Vec v) const {
    return scatter ? VecScatterBegin(scatter, v, ghost, INSERT_VALUES, SCATTER_FORWARD) : 0;
  }
  PetscErrorCode gatherEnd(Vec v) const {
    return scatter ? VecScatterEnd(scatter, v, ghost, INSERT_VALUES, SCATTER_FORWARD) : 0;
  }
  PetscErrorCode gather(Vec v) const {
    PetscFunctionBeginUser;
    PetscCall(gatherBegin(v));
    PetscCall(gatherEnd(v));
    PetscFunctionReturn(0);
  }

  // off = A_o t, t: interleaved Vec with k columns. Only the rows with off-rank columns are written: the
  // others' entries are zero from the start of the solve (ssorCg) and stay so, so the sweeps' hot loop
  // does not clear the whole vector every product.
  PetscErrorCode offRankProduct(PetscInt k, Vec t, std::vector<PetscReal> *off) const {
    PetscFunctionBeginUser;
    PetscCall(gather(t));
    if (ghosts == 0) PetscFunctionReturn(0);
    const PetscScalar *g;
    PetscCall(VecGetArrayRead(ghost, &g));
    for (PetscInt i = 0; i < n; ++i) {
      if (oia[i] == oia[i + 1]) continue;
      for (PetscInt c = 0; c < k; ++c) {
        PetscReal sum = 0.0;
        for (PetscInt e = oia[i]; e < oia[i + 1]; ++e) sum += oa[e] * g[k * oja[e] + c];
        (*off)[k * i + c] = sum;
      }
    }
    PetscCall(VecRestoreArrayRead(ghost, &g));
    PetscFunctionReturn(0);
  }

private:
  // the colour of every rank this one shares couplings with (the owners of the ghost columns)
  PetscErrorCode colourByOwner(Mat A, const PetscInt *garray) {
    PetscFunctionBeginUser;
    const PetscInt *ranges;
    PetscCall(MatGetOwnershipRanges(A, &ranges));
    int size;
    PetscCallMPI(MPI_Comm_size(PetscObjectComm(reinterpret_cast<PetscObject>(A)), &size));
    owner_.resize(ghosts);
    std::vector<int> neighbours;
    for (PetscInt g = 0; g < ghosts; ++g) {
      owner_[g] = static_cast<int>(std::upper_bound(ranges, ranges + size + 1, garray[g]) - ranges) - 1;
      if (neighbours.empty() || neighbours.back() != owner_[g]) neighbours.push_back(owner_[g]);
    }
    std::sort(neighbours.begin(), neighbours.end());
    neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
    colours = colourRanks(PetscObjectComm(reinterpret_cast<PetscObject>(A)), neighbours);
    PetscFunctionReturn(0);
  }

  void sweepOrder() {
    order.resize(n);
    position.resize(n);
    PetscInt interface_rows = 0;
    for (PetscInt i = 0; i < n; ++i) interface_rows += interfaceRow(i) ? 1 : 0;
    const bool interface_first = colours.mine == 0;
    interface_begin = interface_first ? 0 : n - interface_rows;
    interface_end = interface_begin + interface_rows;
    interior_begin = interface_first ? interface_rows : 0;
    interior_end = interior_begin + (n - interface_rows);
    PetscInt next_interface = interface_begin, next_interior = interior_begin;
    for (PetscInt i = 0; i < n; ++i) order[interfaceRow(i) ? next_interface++ : next_interior++] = i;
    for (PetscInt k = 0; k < n; ++k) position[order[k]] = k;
  }

  // row k of the copy: the entries of local row order[k] in columns j with position[j] < k (on one rank,
  // j < i: the plain lower triangle)
  PetscErrorCode copyLowerPart() {
    PetscFunctionBeginUser;
    PetscBool done = PETSC_FALSE;
    PetscInt rows;
    const PetscInt *ia, *ja;
    const PetscScalar *a;
    PetscCall(MatGetRowIJ(diagonal_block, 0, PETSC_FALSE, PETSC_FALSE, &rows, &ia, &ja, &done));
    PetscCheck(done && rows == n, PETSC_COMM_SELF, PETSC_ERR_SUP,
               "blockSsorCg: no CSR access to the diagonal block");
    PetscCall(MatSeqAIJGetArrayRead(diagonal_block, &a));
    li.resize(n + 1);
    diagonal.assign(n, 0.0);
    li[0] = 0;
    // One pass (counting the rows first took a second pass over the block, as long as the copy;
    // docs/performance.md, session 22). On a symmetric pattern L holds half of the off-diagonal entries
    // whatever the order, so that (and one row, written before its entries are sorted out) is the room
    // given; a row that does not fit grows it, so any pattern is copied. The workspace keeps the arrays
    // between solves.
    PetscInt longest = 0;
    for (PetscInt i = 0; i < n; ++i) longest = std::max(longest, ia[i + 1] - ia[i]);
    const auto room = static_cast<std::size_t>(ia[n] / 2 + longest);
    if (lj.size() < room) {
      lj.resize(room);
      la.resize(room);
    }
    PetscInt *cols = lj.data();
    PetscScalar *vals = la.data();
    const PetscInt *pos = position.data();
    PetscInt fill = 0;
    for (PetscInt k = 0; k < n; ++k) {
      const PetscInt i = order[k];
      const auto end = static_cast<std::size_t>(fill + ia[i + 1] - ia[i]);
      if (end > lj.size()) {
        lj.resize(std::max(end, 2 * lj.size()));
        la.resize(lj.size());
        cols = lj.data();
        vals = la.data();
      }
      const PetscInt *d = std::lower_bound(ja + ia[i], ja + ia[i + 1], i);
      if (d < ja + ia[i + 1] && *d == i) diagonal[i] = a[d - ja];
      if (natural()) { // the natural order (one rank): L is each row's prefix j < i
        const PetscInt count = static_cast<PetscInt>(d - (ja + ia[i]));
        std::copy(ja + ia[i], ja + ia[i] + count, cols + fill);
        std::copy(a + ia[i], a + ia[i] + count, vals + fill);
        fill += count;
      } else {
        // written always, kept where the column comes before row k: no branch on the column's place
        for (PetscInt e = ia[i]; e < ia[i + 1]; ++e) {
          cols[fill] = ja[e];
          vals[fill] = a[e];
          fill += pos[ja[e]] < k ? 1 : 0;
        }
      }
      li[k + 1] = fill;
    }
    PetscCall(MatSeqAIJRestoreArrayRead(diagonal_block, &a));
    PetscCall(MatRestoreRowIJ(diagonal_block, 0, PETSC_FALSE, PETSC_FALSE, &rows, &ia, &ja, &done));
    PetscFunctionReturn(0);
  }

  void splitOffRankEntries() {
    for (OffRankPart *part : {&before, &after}) {
      part->i.assign(1, 0);
      part->j.clear();
      part->a.clear();
    }
    for (PetscInt k = interface_begin; k < interface_end; ++k) {
      const PetscInt i = order[k];
      for (PetscInt e = oia[i]; e < oia[i + 1]; ++e) {
        OffRankPart &part = colours.of_rank[owner_[oja[e]]] < colours.mine ? before : after;
        part.j.push_back(oja[e]);
        part.a.push_back(oa[e]);
      }
      before.i.push_back(static_cast<PetscInt>(before.j.size()));
      after.i.push_back(static_cast<PetscInt>(after.j.size()));
    }
  }

  std::vector<int> owner_; // rank of each ghost column
};

// An interleaved array and the Vec over the same memory, for the ghost exchange of the sweeps.
struct SweepVector {
  PetscReal *a = nullptr;
  Vec v = nullptr;
};

// s_c += sign * sum over the ghost entries of interface row q in part: a_ij g(j, c), for the K columns
// (sign -1 in the sweeps, +1 in the product with L)
template <int K>
void addGhosts(const OffRankPart &part, PetscInt q, const PetscScalar *g, PetscReal sign, PetscReal *s) {
  for (PetscInt e = part.i[q]; e < part.i[q + 1]; ++e)
    for (int c = 0; c < K; ++c) s[c] += sign * part.a[e] * g[K * part.j[e] + c];
}

// y = (L + D + L^T) x + A_o x for an interleaved Vec x (d: each column's diagonal, interleaved): one pass
// over L serves both triangles (every local pair is in L once, whatever the order)
template <int K>
PetscErrorCode symmetricProduct(const LocalRows &m, const std::vector<PetscReal> &d, Vec x, PetscReal *y,
                                std::vector<PetscReal> *off) {
  PetscFunctionBeginUser;
  PetscCall(m.offRankProduct(K, x, off));
  const PetscScalar *xx;
  PetscCall(VecGetArrayRead(x, &xx));
  const PetscInt *li = m.li.data(), *lj = m.lj.data();
  const PetscScalar *la = m.la.data();
  for (PetscInt e = 0; e < K * m.n; ++e) y[e] = d[e] * xx[e] + (*off)[e];
  for (PetscInt k = 0; k < m.n; ++k) {
    const PetscInt i = m.order[k];
    PetscReal s[K] = {};
    for (PetscInt e = li[k]; e < li[k + 1]; ++e) {
      const PetscInt j = lj[e];
      const PetscReal v = la[e];
      for (int c = 0; c < K; ++c) {
        s[c] += v * xx[K * j + c];
        y[K * j + c] += v * xx[K * i + c];
      }
    }
    for (int c = 0; c < K; ++c) y[K * i + c] += s[c];
  }
  PetscCall(VecRestoreArrayRead(x, &xx));
  PetscFunctionReturn(0);
}

// z = (D' + L)^-1 w row by row in the sweep order, then out(i, z_i): w(i, c) gives the right-hand side,
// inv_d the inverse of each column's sweep diagonal D' = D / omega (interleaved, K columns). The
// interface rows of a colour go when those of the lower colours have reached this rank (one exchange
// of z each); the interior rows are swept during the first exchange.
template <int K, class Rhs, class Out>
PetscErrorCode forwardSweep(const LocalRows &m, const PetscReal *inv_d, Rhs w, SweepVector z, Out out) {
  PetscFunctionBeginUser;
  const PetscInt *li = m.li.data(), *lj = m.lj.data();
  const PetscScalar *la = m.la.data();
  auto row = [&](PetscInt k, PetscInt i, const PetscScalar *g) {
    PetscReal s[K];
    for (int c = 0; c < K; ++c) s[c] = w(i, c);
    for (PetscInt e = li[k]; e < li[k + 1]; ++e) {
      const PetscInt j = lj[e];
      const PetscReal v = la[e];
      for (int c = 0; c < K; ++c) s[c] -= v * z.a[K * j + c];
    }
    if (g) addGhosts<K>(m.before, k - m.interface_begin, g, -1.0, s);
    for (int c = 0; c < K; ++c) z.a[K * i + c] = s[c] * inv_d[K * i + c];
    out(i, z.a + K * i);
  };
  auto interior = [&] { // in the natural order (one rank) without the indirection: 4 % of a sweep
    if (m.natural())
      for (PetscInt k = 0; k < m.n; ++k) row(k, k, nullptr);
    else
      for (PetscInt k = m.interior_begin; k < m.interior_end; ++k) row(k, m.order[k], nullptr);
  };
  if (m.colours.count == 1) interior();
  for (int colour = 0; colour < m.colours.count; ++colour) {
    if (colour == m.colours.mine) {
      const PetscScalar *g = nullptr;
      if (colour > 0) PetscCall(VecGetArrayRead(m.ghost, &g));
      for (PetscInt k = m.interface_begin; k < m.interface_end; ++k) row(k, m.order[k], g);
      if (colour > 0) PetscCall(VecRestoreArrayRead(m.ghost, &g));
    }
    if (colour + 1 == m.colours.count) break;
    PetscCall(m.gatherBegin(z.v));
    if (colour == 0) interior();
    PetscCall(m.gatherEnd(z.v));
  }
  PetscFunctionReturn(0);
}

// t = (D' + U)^-1 y with U = L^T, from the last row of the sweep order up: once t_i is known, row i of
// L carries it to the rows j before it (t_j -= a_ij t_i), so the sweep reads L as the forward one
// does. The interface rows of a colour go when those of the higher colours have reached this rank; the
// interior rows are swept during the exchange after this rank's interface rows (colour 0: the first).
template <int K, class Rhs>
PetscErrorCode backwardSweep(const LocalRows &m, const PetscReal *inv_d, Rhs y, SweepVector t) {
  PetscFunctionBeginUser;
  const PetscInt *li = m.li.data(), *lj = m.lj.data();
  const PetscScalar *la = m.la.data();
  for (PetscInt e = 0; e < K * m.n; ++e) t.a[e] = y(e / K, static_cast<int>(e % K));
  auto row = [&](PetscInt k, PetscInt i, const PetscScalar *g) {
    PetscReal ti[K];
    for (int c = 0; c < K; ++c) ti[c] = t.a[K * i + c];
    if (g) addGhosts<K>(m.after, k - m.interface_begin, g, -1.0, ti);
    for (int c = 0; c < K; ++c) ti[c] = t.a[K * i + c] = ti[c] * inv_d[K * i + c];
    // the row's entries from its last up, so that the whole sweep streams L strictly downwards: rows
    // descending with entries ascending defeated the hardware prefetcher (60 % of the sweep's samples
    // on the load of a_ij). Each t_j gets one update a row, so the order within a row changes no bit.
    for (PetscInt e = li[k + 1] - 1; e >= li[k]; --e) {
      const PetscInt j = lj[e];
      const PetscReal v = la[e];
      for (int c = 0; c < K; ++c) t.a[K * j + c] -= v * ti[c];
    }
  };
  auto interior = [&] {
    if (m.natural())
      for (PetscInt k = m.n - 1; k >= 0; --k) row(k, k, nullptr);
    else
      for (PetscInt k = m.interior_end - 1; k >= m.interior_begin; --k) row(k, m.order[k], nullptr);
  };
  const int last = m.colours.count - 1, mine = m.colours.mine;
  if (last == 0) interior();
  for (int colour = last; colour >= 0; --colour) {
    if (colour == mine) {
      const PetscScalar *g = nullptr;
      if (colour < last) PetscCall(VecGetArrayRead(m.ghost, &g));
      for (PetscInt k = m.interface_end - 1; k >= m.interface_begin; --k) row(k, m.order[k], g);
      if (colour < last) PetscCall(VecRestoreArrayRead(m.ghost, &g));
    }
    if (colour == 0) break;
    PetscCall(m.gatherBegin(t.v));
    if (colour == (mine > 0 ? mine : last)) interior();
    PetscCall(m.gatherEnd(t.v));
  }
  PetscFunctionReturn(0);
}

// The end of a CG iteration left for the next product to do: dx += alpha p, p = keep rhat + beta p.
template <int K>
struct DeferredUpdate {
  PetscReal alpha[K], keep[K], beta[K];
  PetscReal *dx;
  const PetscReal *rhat;
};

// Everything one solve needs, with the column count K fixed at compile time for the sweeps.
template <int K>
struct SsorCg {
  const LocalRows &m;
  std::vector<PetscReal> &d, &inv_d, &sqrt_d, &off;
  PetscReal omega;  // inv_d holds omega / d: the sweeps' diagonal is D / omega
  SweepVector t, z; // the backward sweep's result, and the forward sweep's (also scratch)

  // q = C^-1 A C^-T p (the header's formula), and pq[c] = p_c . q_c on this rank
  // With `update`, the last iteration's dx += alpha p and the new direction p = keep rhat + beta p are
  // made in the backward sweep's first pass, which reads p anyway: two of the twelve vector streams an
  // iteration fewer, in the same arithmetic (results bit for bit).
  PetscErrorCode apply(PetscReal *p, PetscReal *q, PetscReal *pq, const DeferredUpdate<K> *update) {
    PetscFunctionBeginUser;
    if (update) {
      const DeferredUpdate<K> &u = *update;
      PetscCall(backwardSweep<K>(
          m, inv_d.data(),
          [&](PetscInt i, int c) {
            const PetscInt e = K * i + c;
            u.dx[e] += u.alpha[c] * p[e];
            p[e] = u.keep[c] * u.rhat[e] + u.beta[c] * p[e];
            return sqrt_d[e] * p[e];
          },
          t));
    } else {
      PetscCall(backwardSweep<K>(
          m, inv_d.data(), [&](PetscInt i, int c) { return sqrt_d[K * i + c] * p[K * i + c]; }, t));
    }
    const PetscReal *tt = t.a;
    PetscCall(forwardSweep<K>(
        m, inv_d.data(),
        [&](PetscInt i, int c) {
          const PetscInt e = K * i + c;
          return sqrt_d[e] * p[e] + (1.0 - 2.0 / omega) * d[e] * tt[e];
        },
        z,
        [&](PetscInt i, const PetscReal *zi) {
          for (int c = 0; c < K; ++c) {
            const PetscInt e = K * i + c;
            q[e] = sqrt_d[e] * (tt[e] + zi[c]);
            pq[c] += p[e] * q[e];
          }
        }));
    PetscFunctionReturn(0);
  }

  // r = C rhat = (D' + L) u with u = D^-1/2 rhat (the true residual of the recurrence): its squared norm per
  // column (u in z, the scratch of the sweeps; L's off-rank part reads the ghosts' u)
  PetscErrorCode trueResidualSquares(const PetscReal *rhat, PetscReal *sums) {
    PetscFunctionBeginUser;
    for (PetscInt e = 0; e < K * m.n; ++e) z.a[e] = rhat[e] / sqrt_d[e];
    PetscCall(m.gather(z.v));
    const PetscScalar *g = nullptr;
    if (m.ghost) PetscCall(VecGetArrayRead(m.ghost, &g));
    std::fill(sums, sums + K, 0.0);
    const PetscInt *li = m.li.data(), *lj = m.lj.data();
    const PetscScalar *la = m.la.data();
    for (PetscInt k = 0; k < m.n; ++k) {
      const PetscInt i = m.order[k];
      PetscReal s[K];
      for (int c = 0; c < K; ++c) s[c] = d[K * i + c] / omega * z.a[K * i + c];
      for (PetscInt e = li[k]; e < li[k + 1]; ++e) {
        const PetscInt j = lj[e];
        const PetscReal v = la[e];
        for (int c = 0; c < K; ++c) s[c] += v * z.a[K * j + c];
      }
      if (g && k >= m.interface_begin && k < m.interface_end)
        addGhosts<K>(m.before, k - m.interface_begin, g, 1.0, s);
      for (int c = 0; c < K; ++c) sums[c] += s[c] * s[c];
    }
    if (m.ghost) PetscCall(VecRestoreArrayRead(m.ghost, &g));
    PetscFunctionReturn(0);
  }
};

// the Vec over an interleaved array of the solve's layout (the array must not move while v lives)
PetscErrorCode sweepVector(MPI_Comm comm, std::vector<PetscReal> *array, PetscInt size, SweepVector *s) {
  PetscFunctionBeginUser;
  array->resize(size);
  s->a = array->data();
  PetscCall(VecCreateMPIWithArray(comm, 1, size, PETSC_DECIDE, s->a, &s->v));
  PetscFunctionReturn(0);
}

template <int K>
PetscErrorCode ssorCg(Mat A, const LocalRows &rows, Vec X, const std::vector<Vec> &b,
                      const std::vector<Vec> &x, PetscReal rtol, const std::vector<PetscReal> &atol,
                      PetscInt max_it, BlockCgResult *result, const std::vector<Vec> *diagonal_shift,
                      BlockSsorWorkspace *ws, PetscReal omega) {
  PetscFunctionBeginUser;
  MPI_Comm comm = PetscObjectComm(reinterpret_cast<PetscObject>(A));
  const PetscInt n = rows.n;
  SsorCg<K> s{rows, ws->d, ws->inv_d, ws->sqrt_d, ws->off, omega, {}, {}};
  s.off.assign(K * n, 0.0); // offRankProduct writes only the rows with off-rank columns
  // each column's diagonal a_ii + s_c[i]; SSOR needs it positive (A + diag(s_c) SPD has it so)
  s.d.resize(K * n);
  for (int c = 0; c < K; ++c) {
    const PetscScalar *ss = nullptr;
    if (diagonal_shift) PetscCall(VecGetArrayRead((*diagonal_shift)[c], &ss));
    for (PetscInt i = 0; i < n; ++i) s.d[K * i + c] = rows.diagonal[i] + (ss ? ss[i] : 0.0);
    if (diagonal_shift) PetscCall(VecRestoreArrayRead((*diagonal_shift)[c], &ss));
  }
  PetscReal smallest = s.d.empty() ? 1.0 : *std::min_element(s.d.begin(), s.d.end());
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &smallest, 1, MPIU_REAL, MPI_MIN, comm));
  if (!(smallest > 0)) {
    result->breakdown = true;
    PetscFunctionReturn(0);
  }
  s.inv_d.resize(K * n);
  s.sqrt_d.resize(K * n);
  for (PetscInt e = 0; e < K * n; ++e) {
    s.inv_d[e] = s.omega / s.d[e];
    s.sqrt_d[e] = std::sqrt(s.d[e]);
  }

  // r0 = b - A x0, then rhat = C^-1 r0 = D^1/2 (D' + L)^-1 r0
  PetscCall(sweepVector(comm, &ws->t, K * n, &s.t));
  PetscCall(sweepVector(comm, &ws->z, K * n, &s.z));
  PetscCall(interleave(x, X, true));
  std::vector<PetscReal> &rhat = ws->rhat, &p = ws->p, &q = ws->q, &dx = ws->dx, sums(3 * K, 0.0);
  rhat.resize(K * n);
  p.resize(K * n);
  q.resize(K * n);
  dx.assign(K * n, 0.0);
  {
    PetscCall(PetscLogEventBegin(events().ssor_apply, A, 0, 0, 0));
    std::vector<PetscReal> &r0 = q; // q is free until the first iteration
    PetscCall(symmetricProduct<K>(rows, s.d, X, r0.data(), &s.off));
    PetscCall(PetscLogEventEnd(events().ssor_apply, A, 0, 0, 0));
    for (int c = 0; c < K; ++c) {
      const PetscScalar *bb;
      PetscCall(VecGetArrayRead(b[c], &bb));
      for (PetscInt i = 0; i < n; ++i) {
        const PetscInt e = K * i + c;
        sums[c] += bb[i] * bb[i];
        r0[e] = bb[i] - r0[e];
        sums[K + c] += r0[e] * r0[e];
      }
      PetscCall(VecRestoreArrayRead(b[c], &bb));
    }
    const PetscReal *rr = r0.data();
    PetscCall(forwardSweep<K>(
        rows, s.inv_d.data(), [&](PetscInt i, int c) { return rr[K * i + c]; }, s.z,
        [&](PetscInt i, const PetscReal *zi) {
          for (int c = 0; c < K; ++c) {
            const PetscInt e = K * i + c;
            rhat[e] = s.sqrt_d[e] * zi[c];
            p[e] = rhat[e];
            sums[2 * K + c] += rhat[e] * rhat[e];
          }
        }));
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, sums.data(), 3 * K, MPIU_REAL, MPI_SUM, comm));
  // ratio[c] = |r_c| / |rhat_c| at the last true residual: the stopping test estimates |r_c| from the
  // recurrence's |rhat_c| and computes the true one (half a pass) only when the estimate passes
  PetscReal rho[K], ratio[K], limit[K];
  bool active[K];
  for (int c = 0; c < K; ++c) {
    result->rhs_norm[c] = std::sqrt(sums[c]);
    result->residual[c] = std::sqrt(sums[K + c]);
    rho[c] = sums[2 * K + c];
    ratio[c] = rho[c] > 0 ? result->residual[c] / std::sqrt(rho[c]) : 1.0;
    limit[c] = std::max(rtol * result->rhs_norm[c], atol[c]);
    active[c] = !(result->residual[c] <= limit[c]);
  }
  auto any_active = [&] { return std::any_of(active, active + K, [](bool v) { return v; }); };

  DeferredUpdate<K> update{{}, {}, {}, dx.data(), rhat.data()};
  bool deferred = false; // update holds the last iteration's end, not yet made
  auto finishUpdate = [&] {
    if (!deferred) return;
    for (PetscInt e = 0; e < K * n; ++e) dx[e] += update.alpha[e % K] * p[e];
    deferred = false;
  };
  for (PetscInt it = 0; any_active() && it < max_it; ++it) {
    PetscCall(PetscLogEventBegin(events().ssor_apply, A, 0, 0, 0));
    PetscReal pq[K] = {};
    PetscCall(s.apply(p.data(), q.data(), pq, deferred ? &update : nullptr));
    deferred = false;
    PetscCall(PetscLogEventEnd(events().ssor_apply, A, 0, 0, 0));
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, pq, K, MPIU_REAL, MPI_SUM, comm));
    PetscReal alpha[K] = {};
    for (int c = 0; c < K; ++c) {
      if (!active[c]) continue;
      if (rho[c] == 0) { // solved exactly while waiting for the others: p = 0, nothing left to do
        active[c] = false;
        continue;
      }
      if (!(pq[c] > 0) || !std::isfinite(pq[c])) result->breakdown = true;
      alpha[c] = rho[c] / pq[c];
    }
    if (result->breakdown) break;
    PetscReal next[K] = {};
    for (PetscInt i = 0; i < n; ++i)
      for (int c = 0; c < K; ++c) {
        const PetscInt e = K * i + c;
        rhat[e] -= alpha[c] * q[e];
        next[c] += rhat[e] * rhat[e];
      }
    // dx += alpha p: with the next product, or at the end (finishUpdate)
    std::copy(alpha, alpha + K, update.alpha);
    deferred = true;
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, next, K, MPIU_REAL, MPI_SUM, comm));
    // the true residuals are computed when every column still iterating has an estimate below its limit:
    // a pass serves all columns whether they iterate or not, so a column that could stop earlier goes on
    // until the last one can, and one check (half a pass) a solve suffices
    bool check = true;
    for (int c = 0; c < K; ++c) {
      if (!active[c]) continue;
      ++result->iterations[c];
      result->residual[c] = ratio[c] * std::sqrt(next[c]); // the estimate until checked
      if (!std::isfinite(next[c])) result->breakdown = true;
      check = check && result->residual[c] <= limit[c];
    }
    if (result->breakdown) break;
    if (check) {
      PetscReal true_sums[K];
      PetscCall(s.trueResidualSquares(rhat.data(), true_sums));
      PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, true_sums, K, MPIU_REAL, MPI_SUM, comm));
      for (int c = 0; c < K; ++c) {
        if (!active[c]) continue;
        result->residual[c] = std::sqrt(true_sums[c]);
        if (next[c] > 0) ratio[c] = result->residual[c] / std::sqrt(next[c]);
      }
    }
    // p = rhat + beta p for the columns still iterating (the others keep p: beta 1 and no rhat), made
    // with the next product from update
    PetscReal *beta = update.beta, *keep = update.keep;
    for (int c = 0; c < K; ++c) {
      beta[c] = 1.0;
      keep[c] = 0.0;
      if (!active[c]) continue;
      beta[c] = next[c] / rho[c];
      rho[c] = next[c];
      active[c] = !(check && result->residual[c] <= limit[c]);
      if (active[c])
        keep[c] = 1.0;
      else
        beta[c] = 1.0;
    }
  }
  finishUpdate(); // the last iteration's dx (its p is not needed)
  result->converged = !result->breakdown && !any_active();

  // x = x0 + C^-T dx = x0 + (D' + U)^-1 D^1/2 dx
  PetscScalar *xx;
  PetscCall(VecGetArray(X, &xx));
  PetscCall(backwardSweep<K>(
      rows, s.inv_d.data(), [&](PetscInt i, int c) { return s.sqrt_d[K * i + c] * dx[K * i + c]; }, s.z));
  for (PetscInt e = 0; e < K * n; ++e) xx[e] += s.z.a[e];
  PetscCall(VecRestoreArray(X, &xx));
  PetscCall(interleave(x, X, false));
  PetscCall(VecDestroy(&s.t.v));
  PetscCall(VecDestroy(&s.z.v));
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode blockSsorCg(Mat A, const std::vector<Vec> &b, const std::vector<Vec> &x, PetscReal rtol,
                           const std::vector<PetscReal> &atol, PetscInt max_it, BlockCgResult *result,
                           const std::vector<Vec> *diagonal_shift, BlockSsorWorkspace *workspace,
                           PetscReal omega) {
  PetscFunctionBeginUser;
  BlockSsorWorkspace local;
  BlockSsorWorkspace *ws = workspace ? workspace : &local;
  const PetscInt k = static_cast<PetscInt>(b.size());
  PetscCheck(k >= 1 && k <= 3 && x.size() == b.size() && atol.size() == b.size() &&
                 (!diagonal_shift || diagonal_shift->size() == b.size()),
             PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ,
             "blockSsorCg: 1 to 3 columns, as many b, x, atol and shifts");
  PetscCheck(omega > 0 && omega < 2, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE,
             "blockSsorCg: the relaxation factor %g must be in (0, 2)", static_cast<double>(omega));
  PetscCall(PetscLogEventBegin(events().ssor_solve, A, 0, 0, 0));
  result->iterations.assign(k, 0);
  result->residual.assign(k, 0.0);
  result->rhs_norm.assign(k, 0.0);
  result->converged = false;
  result->breakdown = false;
  LocalRows rows(ws);
  Vec X; // the interleaved solution, and the layout of the vectors whose ghosts the sweeps gather
  {
    PetscInt n, N;
    PetscCall(MatGetLocalSize(A, &n, nullptr));
    PetscCall(MatGetSize(A, &N, nullptr));
    PetscCall(VecCreateMPI(PetscObjectComm(reinterpret_cast<PetscObject>(A)), k * n, k * N, &X));
  }
  PetscCall(PetscLogEventBegin(events().ssor_setup, A, 0, 0, 0));
  PetscCall(rows.setUp(A, k, X));
  PetscCall(PetscLogEventEnd(events().ssor_setup, A, 0, 0, 0));
  switch (k) {
  case 1:
    PetscCall(ssorCg<1>(A, rows, X, b, x, rtol, atol, max_it, result, diagonal_shift, ws, omega));
    break;
  case 2:
    PetscCall(ssorCg<2>(A, rows, X, b, x, rtol, atol, max_it, result, diagonal_shift, ws, omega));
    break;
  default:
    PetscCall(ssorCg<3>(A, rows, X, b, x, rtol, atol, max_it, result, diagonal_shift, ws, omega));
    break;
  }
  PetscCall(rows.destroy());
  PetscCall(VecDestroy(&X));
  PetscCall(PetscLogEventEnd(events().ssor_solve, A, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscReal ssorRelaxation(PetscReal margin) {
  return 1.0 + 0.6 * (1.0 - std::sqrt(std::min<PetscReal>(1.0, std::max<PetscReal>(0.0, margin))));
}

} // namespace granular_isph
