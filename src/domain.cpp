#include "granular_isph/domain.hpp"

#include "granular_isph/record_exchange.hpp"

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace granular_isph {

Domain::Domain(MPI_Comm comm, const CellGrid &grid) : comm_(comm), grid_(grid) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  cell_owner_.assign(grid_.numCells(), 0);
}

PetscErrorCode Domain::setCellOwner(const std::vector<int> &owner) {
  PetscFunctionBeginUser;
  PetscCheck(static_cast<std::int64_t>(owner.size()) == grid_.numCells(), PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ,
             "cell owner map has %zu cells, grid has %lld", owner.size(),
             static_cast<long long>(grid_.numCells()));
  for (int r : owner)
    PetscCheck(r >= 0 && r < size_, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "cell owner %d", r);
  cell_owner_ = owner;
  PetscFunctionReturn(0);
}

namespace {
// Graph of the cells: an edge between cells that share a face, edge or corner (periodic wrap included).
void buildCellGraph(const CellGrid &grid, std::vector<idx_t> *xadj, std::vector<idx_t> *adjncy) {
  const std::int64_t n = grid.numCells();
  const int d = grid.dim();
  xadj->assign(n + 1, 0);
  adjncy->clear();
  std::vector<std::int64_t> nb;
  for (std::int64_t c = 0; c < n; ++c) {
    const auto cc = grid.coordsOfIndex(c);
    nb.clear();
    for (int oz = (d == 3 ? -1 : 0); oz <= (d == 3 ? 1 : 0); ++oz)
      for (int oy = -1; oy <= 1; ++oy)
        for (int ox = -1; ox <= 1; ++ox) {
          std::int64_t k;
          std::array<int, 3> image;
          if (grid.neighbour(cc, {ox, oy, oz}, &k, &image) && k != c) nb.push_back(k);
        }
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    for (auto k : nb) adjncy->push_back(static_cast<idx_t>(k));
    (*xadj)[c + 1] = static_cast<idx_t>(adjncy->size());
  }
}
} // namespace

PetscErrorCode Domain::partition(const ParticleStore &store, int position) {
  PetscFunctionBeginUser;
  const std::int64_t ncells = grid_.numCells();
  // per cell: all particles, then (with a class) the class's, interleaved as METIS takes its
  // constraints
  const int ncon = class_field_ >= 0 ? 2 : 1;
  std::vector<std::int64_t> local_counts(ncon * ncells, 0), counts;
  const double *x = store.real(position);
  for (std::size_t i = 0; i < store.numOwned(); ++i) {
    const std::int64_t c = grid_.cellOf(&x[3 * i]);
    ++local_counts[ncon * c];
    if (inClass(store, i)) ++local_counts[ncon * c + 1];
  }
  if (rank_ == 0) counts.resize(local_counts.size());
  PetscCallMPI(MPI_Reduce(local_counts.data(), rank_ == 0 ? counts.data() : nullptr,
                          static_cast<int>(local_counts.size()), MPI_INT64_T, MPI_SUM, 0, comm_));
  std::vector<int> owner(ncells, 0);
  int status = METIS_OK;
  if (rank_ == 0 && size_ > 1) {
    std::vector<idx_t> xadj, adjncy;
    buildCellGraph(grid_, &xadj, &adjncy);
    // Empty cells weigh 1 and a particle 64: METIS needs a positive total, and a near-zero weight for
    // empty cells keeps the balance about particles while the parts stay compact.
    std::vector<idx_t> vwgt(counts.size());
    for (std::size_t k = 0; k < counts.size(); ++k) vwgt[k] = static_cast<idx_t>(1 + 64 * counts[k]);
    idx_t nvtxs = static_cast<idx_t>(ncells), nconstraints = ncon, nparts = size_, objval = 0;
    idx_t options[METIS_NOPTIONS];
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_NUMBERING] = 0;
    options[METIS_OPTION_SEED] = 12345;
    std::vector<idx_t> part(ncells, 0);
    // METIS's default tolerance (3 % over the mean) for all particles, 1 % for the fluid, whose rows
    // are the step's work: with 3 % the 400k tank's rank 1 held 6.5 % more fluid pairs than rank 0
    real_t tolerance[2] = {1.03, 1.01};
    if (ncells >= nparts) {
      status = METIS_PartGraphKway(&nvtxs, &nconstraints, xadj.data(), adjncy.data(), vwgt.data(), nullptr,
                                   nullptr, &nparts, nullptr, ncon == 2 ? tolerance : nullptr, options,
                                   &objval, part.data());
    } else {
      std::iota(part.begin(), part.end(), 0);
    }
    for (std::int64_t c = 0; c < ncells; ++c) owner[c] = static_cast<int>(part[c]);
  }
  PetscCallMPI(MPI_Bcast(&status, 1, MPI_INT, 0, comm_));
  PetscCheck(status == METIS_OK, comm_, PETSC_ERR_LIB, "METIS_PartGraphKway failed with status %d", status);
  PetscCallMPI(MPI_Bcast(owner.data(), static_cast<int>(ncells), MPI_INT, 0, comm_));
  cell_owner_.swap(owner);
  ++repartitions_;
  PetscFunctionReturn(0);
}

PetscErrorCode Domain::migrate(ParticleStore *store, int position, int id, int global_row,
                               MigrationStats *stats) {
  PetscFunctionBeginUser;
  const int d = grid_.dim();
  store->resize(store->numOwned(), 0);
  const std::size_t n = store->numOwned();
  double *x = store->real(position);
  // 1. wrap periodic directions, mark particles that left the domain
  std::vector<int> dest(n);
  std::int64_t lost = 0;
  for (std::size_t i = 0; i < n; ++i) {
    bool inside = true;
    for (int a = 0; a < d; ++a) {
      double &xa = x[3 * i + a];
      const double lo = grid_.lo()[a], len = grid_.length(a);
      if (grid_.periodic()[a]) {
        if (xa < lo || xa >= lo + len) xa -= len * std::floor((xa - lo) / len);
        if (xa >= lo + len) xa = lo; // guards the rounding of the line above
      } else if (!(xa >= lo && xa <= lo + len)) {
        inside = false; // also catches NaN
      }
    }
    dest[i] = inside ? cell_owner_[grid_.cellOf(&x[3 * i])] : -1;
    if (!inside) ++lost;
  }
  // 2. exchange the particles that change rank
  std::vector<int> send_counts(size_, 0), recv_counts;
  std::int64_t leaving = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (dest[i] >= 0 && dest[i] != rank_) {
      ++send_counts[dest[i]];
      ++leaving;
    }
  std::int64_t counts_local[2] = {leaving, lost}, counts_global[2];
  PetscCallMPI(MPI_Allreduce(counts_local, counts_global, 2, MPI_INT64_T, MPI_SUM, comm_));
  std::vector<std::size_t> keep;
  keep.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (dest[i] == rank_) keep.push_back(i);
  std::size_t received = 0;
  if (counts_global[0] > 0) {
    const std::size_t bytes = store->bytesPerParticle(kMigrate | kCarry);
    std::vector<std::vector<char>> per_rank(size_);
    for (std::size_t i = 0; i < n; ++i)
      if (dest[i] >= 0 && dest[i] != rank_) store->pack(i, kMigrate | kCarry, &per_rank[dest[i]]);
    std::vector<char> send_buf, recv_buf;
    for (auto &b : per_rank) send_buf.insert(send_buf.end(), b.begin(), b.end());
    PetscCall(exchangeRecords(comm_, bytes, send_counts, send_buf, &recv_counts, &recv_buf));
    received = recv_buf.size() / bytes;
    // Arrivals go into slots n, n+1, ...; then one permutation keeps, appends and sorts.
    store->resize(n, received);
    const char *cursor = recv_buf.data();
    for (std::size_t k = 0; k < received; ++k) cursor = store->unpack(n + k, kMigrate | kCarry, cursor);
    for (std::size_t k = 0; k < received; ++k) keep.push_back(n + k);
  }
  // 3. order by (cell, x, id): deterministic whatever the arrival order; x within a cell is the order in
  // which the neighbour search reads a cell (buildNeighborList), so the pairs come out by index
  x = store->real(position);
  const std::int64_t *ids = store->integer(id);
  std::vector<std::int64_t> cell(store->numLocal());
  for (auto i : keep) cell[i] = grid_.cellOf(&x[3 * i]);
  orderByCell(grid_.numCells(), cell, x, ids, &keep);
  store->permuteOwned(keep);
  // 4. rows of the distributed matrices
  const std::int64_t mine = static_cast<std::int64_t>(store->numOwned());
  std::int64_t first = 0;
  PetscCallMPI(MPI_Exscan(&mine, &first, 1, MPI_INT64_T, MPI_SUM, comm_));
  if (rank_ == 0) first = 0;
  std::int64_t *rows = store->integer(global_row);
  for (std::int64_t i = 0; i < mine; ++i) rows[i] = first + i;
  // 5. statistics: {all, class} owned here, summed and maximised over the ranks
  std::int64_t owned[2] = {mine, 0}, total[2] = {0, 0}, most[2] = {0, 0};
  for (std::int64_t i = 0; i < mine; ++i) owned[1] += inClass(*store, static_cast<std::size_t>(i));
  PetscCallMPI(MPI_Allreduce(owned, total, 2, MPI_INT64_T, MPI_SUM, comm_));
  PetscCallMPI(MPI_Allreduce(owned, most, 2, MPI_INT64_T, MPI_MAX, comm_));
  auto maxOverMean = [&](int k) {
    return total[k] > 0 ? static_cast<double>(most[k]) * size_ / static_cast<double>(total[k]) : 1.0;
  };
  stats->sent = counts_global[0];
  stats->lost = counts_global[1];
  stats->total = total[0];
  stats->max_owned = most[0];
  stats->class_imbalance = maxOverMean(1);
  stats->imbalance = std::max(maxOverMean(0), stats->class_imbalance);
  PetscFunctionReturn(0);
}

PetscErrorCode Domain::rebalanceIfNeeded(ParticleStore *store, int position, int id, int global_row,
                                         double threshold, MigrationStats *stats, PetscBool *done) {
  PetscFunctionBeginUser;
  *done = PETSC_FALSE;
  if (size_ == 1 || stats->imbalance <= threshold) PetscFunctionReturn(0);
  PetscCall(partition(*store, position));
  MigrationStats after;
  PetscCall(migrate(store, position, id, global_row, &after));
  after.lost += stats->lost;
  *stats = after;
  *done = PETSC_TRUE;
  PetscFunctionReturn(0);
}

} // namespace granular_isph
