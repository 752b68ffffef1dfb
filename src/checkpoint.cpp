#include "granular_isph/checkpoint.hpp"

#include "granular_isph/errors.hpp"
#include "granular_isph/hdf5_io.hpp"

#include <algorithm>

namespace granular_isph {

PetscErrorCode writeCheckpoint(MPI_Comm comm, const std::string &path, const Config &config,
                               const ParticleStore &store, const Domain &domain, const Clock &clock,
                               const std::vector<OutputRecord> &history) {
  PetscFunctionBeginUser;
  int size, rank;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  const std::int64_t n = static_cast<std::int64_t>(store.numOwned());
  std::int64_t offset, total;
  PetscCall(globalOffset(comm, n, &offset, &total));
  const std::string tmp = path + ".tmp";
  {
    H5File file;
    PetscCall(file.create(comm, tmp));
    const hid_t root = file.id();
    PetscCall(writeAttribute(root, "step", clock.step));
    PetscCall(writeAttribute(root, "time", clock.time));
    PetscCall(writeAttribute(root, "dt", clock.dt));
    PetscCall(writeAttribute(root, "next_output", clock.next_output));
    PetscCall(writeAttribute(root, "next_checkpoint", clock.next_checkpoint));
    PetscCall(writeAttribute(root, "ranks", static_cast<std::int64_t>(size)));
    PetscCall(writeAttribute(root, "dim", static_cast<std::int64_t>(config.dim)));
    PetscCall(writeAttribute(root, "options", config.effectiveOptionsText()));
    PetscCall(writeAttribute(root, "version", std::string(GRANULAR_ISPH_VERSION)));
    for (int a = 0; a < 3; ++a) {
      PetscCall(writeAttribute(root, "domain_lo" + std::to_string(a), domain.grid().lo()[a]));
      PetscCall(writeAttribute(root, "domain_hi" + std::to_string(a), domain.grid().hi()[a]));
    }
    const auto &counts = domain.grid().counts();
    for (int a = 0; a < 3; ++a)
      PetscCall(writeAttribute(root, "grid_n" + std::to_string(a), static_cast<std::int64_t>(counts[a])));
    hid_t particles = H5Gcreate2(root, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (const auto &f : store.realFields())
      if (f.flags & kMigrate)
        PetscCall(
            writeRows(file, particles, f.name, H5T_NATIVE_DOUBLE, f.data.data(), n, f.ncomp, offset, total));
    for (const auto &f : store.intFields())
      if (f.flags & kMigrate)
        PetscCall(writeRows(file, particles, f.name, H5T_NATIVE_INT64, f.data.data(), n, 1, offset, total));
    H5Gclose(particles);
    // replicated data, written by rank 0's rows only
    const std::int64_t ncells = domain.grid().numCells();
    PetscCall(writeRows(file, root, "cell_owner", H5T_NATIVE_INT, domain.cellOwner().data(),
                        rank == 0 ? ncells : 0, 1, 0, ncells));
    const std::int64_t nh = static_cast<std::int64_t>(history.size()), mine = rank == 0 ? nh : 0;
    std::vector<std::int64_t> steps(nh), counts_written(nh);
    std::vector<double> times(nh);
    for (std::int64_t k = 0; k < nh; ++k) {
      steps[k] = history[k].step;
      times[k] = history[k].time;
      counts_written[k] = history[k].count;
    }
    PetscCall(writeRows(file, root, "history_step", H5T_NATIVE_INT64, steps.data(), mine, 1, 0, nh));
    PetscCall(writeRows(file, root, "history_time", H5T_NATIVE_DOUBLE, times.data(), mine, 1, 0, nh));
    PetscCall(
        writeRows(file, root, "history_count", H5T_NATIVE_INT64, counts_written.data(), mine, 1, 0, nh));
  }
  PetscCall(commitFile(comm, tmp, path));
  PetscFunctionReturn(0);
}

PetscErrorCode readCheckpointDomain(MPI_Comm comm, const std::string &path, Vec3 *lo, Vec3 *hi) {
  PetscFunctionBeginUser;
  H5File file;
  PetscCall(file.openRead(comm, path));
  GISPH_INPUT_CHECK(H5Aexists(file.id(), "domain_lo0") > 0,
                    "-restart %s: not a granular_isph checkpoint (no domain attributes)", path.c_str());
  for (int a = 0; a < 3; ++a) {
    PetscCall(readAttribute(file.id(), "domain_lo" + std::to_string(a), &(*lo)[a]));
    PetscCall(readAttribute(file.id(), "domain_hi" + std::to_string(a), &(*hi)[a]));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode readCheckpoint(MPI_Comm comm, const std::string &path, const Config &config,
                              ParticleStore *store, Domain *domain, Clock *clock,
                              std::vector<OutputRecord> *history, PetscBool *owner_restored) {
  PetscFunctionBeginUser;
  int size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  H5File file;
  PetscCall(file.openRead(comm, path));
  const hid_t root = file.id();
  GISPH_INPUT_CHECK(H5Lexists(root, "particles", H5P_DEFAULT) > 0 && H5Aexists(root, "step") > 0,
                    "-restart %s: not a granular_isph checkpoint (no /particles group or step attribute)",
                    path.c_str());
  std::int64_t dim = 0, ranks = 0;
  PetscCall(readAttribute(root, "dim", &dim));
  GISPH_INPUT_CHECK(dim == config.dim, "-restart %s: the checkpoint is %dD, the run is -dim %d", path.c_str(),
                    static_cast<int>(dim), config.dim);
  PetscCall(readAttribute(root, "step", &clock->step));
  PetscCall(readAttribute(root, "time", &clock->time));
  PetscCall(readAttribute(root, "dt", &clock->dt));
  PetscCall(readAttribute(root, "next_output", &clock->next_output));
  PetscCall(readAttribute(root, "next_checkpoint", &clock->next_checkpoint));
  PetscCall(readAttribute(root, "ranks", &ranks));
  hid_t particles = H5Gopen2(root, "particles", H5P_DEFAULT);
  std::int64_t total = 0;
  int cols = 0;
  GISPH_INPUT_CHECK(datasetShape(particles, "id", &total, &cols), "-restart %s: no /particles/id",
                    path.c_str());
  std::int64_t offset, count;
  evenBlock(comm, total, &offset, &count);
  store->resize(static_cast<std::size_t>(count), 0);
  for (auto &f : store->realFields()) {
    if (!(f.flags & kMigrate)) continue;
    std::int64_t rows;
    int c;
    if ((f.flags & kRestartOptional) && H5Lexists(particles, f.name.c_str(), H5P_DEFAULT) <= 0) {
      std::fill(f.data.begin(), f.data.end(), 0.0);
      continue;
    }
    GISPH_INPUT_CHECK(datasetShape(particles, f.name, &rows, &c) && rows == total && c == f.ncomp,
                      "-restart %s: field %s missing or of the wrong shape", path.c_str(), f.name.c_str());
    PetscCall(readRows(file, particles, f.name, H5T_NATIVE_DOUBLE, f.data.data(), count, f.ncomp, offset));
  }
  for (auto &f : store->intFields()) {
    if (!(f.flags & kMigrate)) continue;
    std::int64_t rows;
    int c;
    GISPH_INPUT_CHECK(datasetShape(particles, f.name, &rows, &c) && rows == total,
                      "-restart %s: field %s missing or of the wrong shape", path.c_str(), f.name.c_str());
    PetscCall(readRows(file, particles, f.name, H5T_NATIVE_INT64, f.data.data(), count, 1, offset));
  }
  H5Gclose(particles);
  std::int64_t nh = 0;
  datasetShape(root, "history_step", &nh, &cols);
  std::vector<std::int64_t> steps(nh), counts(nh);
  std::vector<double> times(nh);
  PetscCall(readRows(file, root, "history_step", H5T_NATIVE_INT64, steps.data(), nh, 1, 0));
  PetscCall(readRows(file, root, "history_time", H5T_NATIVE_DOUBLE, times.data(), nh, 1, 0));
  PetscCall(readRows(file, root, "history_count", H5T_NATIVE_INT64, counts.data(), nh, 1, 0));
  history->clear();
  for (std::int64_t k = 0; k < nh; ++k) history->push_back({steps[k], times[k], counts[k]});
  // the ownership map is only meaningful for the same rank count and grid
  bool same_grid = ranks == size;
  const auto &n = domain->grid().counts();
  for (int a = 0; a < 3; ++a) {
    std::int64_t na = 0;
    PetscCall(readAttribute(root, "grid_n" + std::to_string(a), &na));
    same_grid = same_grid && na == n[a];
  }
  *owner_restored = PETSC_FALSE;
  if (same_grid) {
    std::vector<int> owner(domain->grid().numCells());
    PetscCall(readRows(file, root, "cell_owner", H5T_NATIVE_INT, owner.data(),
                       static_cast<std::int64_t>(owner.size()), 1, 0));
    PetscCall(domain->setCellOwner(owner));
    *owner_restored = PETSC_TRUE;
  }
  PetscFunctionReturn(0);
}

} // namespace granular_isph
