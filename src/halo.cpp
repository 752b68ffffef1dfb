#include "granular_isph/halo.hpp"

#include "granular_isph/record_exchange.hpp"

#include <algorithm>

namespace granular_isph {

Halo::~Halo() {
  destroy();
}

PetscErrorCode Halo::destroy() {
  PetscFunctionBeginUser;
  if (sf_) PetscCall(PetscSFDestroy(&sf_));
  for (auto &u : units_) PetscCallMPI(MPI_Type_free(&u.second));
  units_.clear();
  PetscFunctionReturn(0);
}

PetscErrorCode Halo::unitFor(int ncomp, MPI_Datatype *unit) {
  PetscFunctionBeginUser;
  auto it = units_.find(ncomp);
  if (it == units_.end()) {
    MPI_Datatype t;
    PetscCallMPI(MPI_Type_contiguous(ncomp, MPI_DOUBLE, &t));
    PetscCallMPI(MPI_Type_commit(&t));
    it = units_.emplace(ncomp, t).first;
  }
  *unit = it->second;
  PetscFunctionReturn(0);
}

namespace {
struct SendEntry {
  int rank;
  std::int64_t index;
  int image; // (ix+1) + 3 (iy+1) + 9 (iz+1), image components in {-1, 0, 1}
};
} // namespace

PetscErrorCode Halo::build(const Domain &domain, ParticleStore *store, int position) {
  PetscFunctionBeginUser;
  PetscCall(destroy());
  comm_ = domain.comm();
  position_ = position;
  int rank, size;
  PetscCallMPI(MPI_Comm_rank(comm_, &rank));
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  const CellGrid &grid = domain.grid();
  const auto &owner = domain.cellOwner();
  const int d = grid.dim();
  const std::size_t n = store->numOwned();
  PetscCheck(store->numGhosts() == 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE,
             "halo build needs a store without ghosts");
  // 1. who needs which owned particle: the owners of the adjacent cells (and ourselves for images)
  std::vector<SendEntry> sends;
  const double *x = store->real(position);
  std::array<std::pair<int, int>, 27> targets;
  int ntargets = 0;
  // The targets depend on the cell only, and the owned particles are stored by cell (Domain::migrate):
  // found once per run of particles in one cell instead of 27 cell lookups per particle.
  std::array<int, 3> last_cell = {-1, -1, -1};
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = grid.coordsOf(&x[3 * i]);
    if (c != last_cell) {
      last_cell = c;
      ntargets = 0;
      for (int oz = (d == 3 ? -1 : 0); oz <= (d == 3 ? 1 : 0); ++oz)
        for (int oy = -1; oy <= 1; ++oy)
          for (int ox = -1; ox <= 1; ++ox) {
            std::int64_t k;
            std::array<int, 3> image;
            if (!grid.neighbour(c, {ox, oy, oz}, &k, &image)) continue;
            const int r = owner[k];
            const int code = (image[0] + 1) + 3 * (image[1] + 1) + 9 * (image[2] + 1);
            if (r == rank && code == 13) continue; // a local neighbour, no copy needed
            bool seen = false;
            for (int t = 0; t < ntargets; ++t)
              seen = seen || (targets[t].first == r && targets[t].second == code);
            if (!seen) targets[ntargets++] = {r, code};
          }
    }
    for (int t = 0; t < ntargets; ++t)
      sends.push_back({targets[t].first, static_cast<std::int64_t>(i), targets[t].second});
  }
  std::stable_sort(sends.begin(), sends.end(),
                   [](const SendEntry &a, const SendEntry &b) { return a.rank < b.rank; });
  // 2. one message per destination: (index, image, kHalo fields) per particle
  const std::size_t bytes = 2 * sizeof(std::int64_t) + store->bytesPerParticle(kHalo);
  std::vector<int> send_counts(size, 0), recv_counts;
  for (const auto &s : sends) ++send_counts[s.rank];
  std::vector<char> send_buf, recv_buf;
  send_buf.reserve(sends.size() * bytes);
  for (const auto &s : sends) {
    const std::int64_t header[2] = {s.index, s.image};
    const char *p = reinterpret_cast<const char *>(header);
    send_buf.insert(send_buf.end(), p, p + sizeof header);
    store->pack(static_cast<std::size_t>(s.index), kHalo, &send_buf);
  }
  PetscCall(exchangeRecords(comm_, bytes, send_counts, send_buf, &recv_counts, &recv_buf));
  const std::size_t nghost = recv_buf.size() / bytes;
  // 3. append the ghosts and remember where each came from
  store->resize(n, nghost);
  shifts_.assign(3 * nghost, 0.0);
  source_ranks_.clear();
  std::vector<PetscSFNode> remote(nghost);
  const char *cursor = recv_buf.data();
  std::size_t g = 0;
  for (int r = 0; r < size; ++r) {
    if (recv_counts[r] > 0) source_ranks_.push_back(r);
    for (int k = 0; k < recv_counts[r]; ++k, ++g) {
      std::int64_t header[2];
      std::copy(cursor, cursor + sizeof header, reinterpret_cast<char *>(header));
      cursor += sizeof header;
      cursor = store->unpack(n + g, kHalo, cursor);
      remote[g].rank = r;
      remote[g].index = static_cast<PetscInt>(header[0]);
      const int code = static_cast<int>(header[1]);
      const int image[3] = {code % 3 - 1, (code / 3) % 3 - 1, code / 9 - 1};
      for (int a = 0; a < 3; ++a) shifts_[3 * g + a] = image[a] * (a < d ? grid.length(a) : 0.0);
    }
  }
  applyShifts(store);
  // 4. the star forest used by every later gather
  PetscCall(PetscSFCreate(comm_, &sf_));
  PetscCall(PetscSFSetGraph(sf_, static_cast<PetscInt>(n), static_cast<PetscInt>(nghost), nullptr,
                            PETSC_COPY_VALUES, remote.data(), PETSC_COPY_VALUES));
  PetscCall(PetscSFSetUp(sf_));
  PetscFunctionReturn(0);
}

void Halo::applyShifts(ParticleStore *store) const {
  double *x = store->real(position_) + 3 * store->numOwned();
  for (std::size_t k = 0; k < shifts_.size(); ++k) x[k] += shifts_[k];
}

PetscErrorCode Halo::gatherReal(ParticleStore *store, int handle) {
  PetscFunctionBeginUser;
  PetscCheck(sf_, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "halo gather before build");
  RealField &f = store->realFields()[handle];
  PetscCheck(f.data.size() == f.ncomp * store->numLocal(), PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ,
             "field %s has %zu values, expected %zu", f.name.c_str(), f.data.size(),
             f.ncomp * store->numLocal());
  MPI_Datatype unit;
  PetscCall(unitFor(f.ncomp, &unit));
  double *owned = f.data.data(), *ghosts = owned + f.ncomp * store->numOwned();
  PetscCall(PetscSFBcastBegin(sf_, unit, owned, ghosts, MPI_REPLACE));
  PetscCall(PetscSFBcastEnd(sf_, unit, owned, ghosts, MPI_REPLACE));
  if (handle == position_) applyShifts(store);
  PetscFunctionReturn(0);
}

PetscErrorCode Halo::gatherInt(ParticleStore *store, int handle) {
  PetscFunctionBeginUser;
  PetscCheck(sf_, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "halo gather before build");
  IntField &f = store->intFields()[handle];
  PetscCheck(f.data.size() == store->numLocal(), PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ,
             "field %s has %zu values, expected %zu", f.name.c_str(), f.data.size(), store->numLocal());
  std::int64_t *owned = f.data.data(), *ghosts = owned + store->numOwned();
  PetscCall(PetscSFBcastBegin(sf_, MPI_INT64_T, owned, ghosts, MPI_REPLACE));
  PetscCall(PetscSFBcastEnd(sf_, MPI_INT64_T, owned, ghosts, MPI_REPLACE));
  PetscFunctionReturn(0);
}

PetscErrorCode Halo::scatterAddReal(ParticleStore *store, int handle) {
  PetscFunctionBeginUser;
  PetscCheck(sf_, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "halo scatter before build");
  RealField &f = store->realFields()[handle];
  MPI_Datatype unit;
  PetscCall(unitFor(f.ncomp, &unit));
  double *owned = f.data.data(), *ghosts = owned + f.ncomp * store->numOwned();
  PetscCall(PetscSFReduceBegin(sf_, unit, ghosts, owned, MPI_SUM));
  PetscCall(PetscSFReduceEnd(sf_, unit, ghosts, owned, MPI_SUM));
  PetscFunctionReturn(0);
}

PetscErrorCode numberSelectedRows(MPI_Comm comm, const std::vector<char> &selected, int rows,
                                  ParticleStore *store, Halo *halo, PetscInt *nlocal) {
  PetscFunctionBeginUser;
  PetscInt count = 0;
  for (std::size_t i = 0; i < store->numOwned(); ++i) count += selected[i] ? 1 : 0;
  PetscInt first = 0;
  PetscCallMPI(MPI_Exscan(&count, &first, 1, MPIU_INT, MPI_SUM, comm));
  int rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) first = 0;
  std::int64_t *r = store->integer(rows);
  PetscInt next = first;
  for (std::size_t i = 0; i < store->numOwned(); ++i) r[i] = selected[i] ? next++ : -1;
  PetscCall(halo->gatherInt(store, rows));
  *nlocal = count;
  PetscFunctionReturn(0);
}

} // namespace granular_isph
