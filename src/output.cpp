#include "granular_isph/output.hpp"

#include "granular_isph/hdf5_io.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

namespace granular_isph {

std::string stepName(std::int64_t step) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06lld", static_cast<long long>(step));
  return buf;
}

PetscErrorCode makeDirectory(const std::string &path) {
  PetscFunctionBeginUser;
  std::string partial;
  std::stringstream ss(path);
  std::string piece;
  if (!path.empty() && path[0] == '/') partial = "/";
  while (std::getline(ss, piece, '/')) {
    if (piece.empty()) continue;
    partial += piece + "/";
    if (mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST)
      SETERRQ(PETSC_COMM_SELF, PETSC_ERR_USER_INPUT, "-output_dir %s: cannot create directory %s: %s",
              path.c_str(), partial.c_str(), std::strerror(errno));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode writeTextFileAtomically(const std::string &path, const std::string &text) {
  PetscFunctionBeginUser;
  const std::string tmp = path + ".tmp";
  FILE *f = std::fopen(tmp.c_str(), "w");
  PetscCheck(f, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "cannot write %s: %s", tmp.c_str(),
             std::strerror(errno));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  PetscCheck(std::fclose(f) == 0 && ok, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot write %s",
             tmp.c_str());
  PetscCheck(std::rename(tmp.c_str(), path.c_str()) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE,
             "cannot rename %s: %s", tmp.c_str(), std::strerror(errno));
  PetscFunctionReturn(0);
}

PetscErrorCode commitFile(MPI_Comm comm, const std::string &tmp, const std::string &final_path) {
  PetscFunctionBeginUser;
  int rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Barrier(comm));
  int status = 0;
  if (rank == 0) status = std::rename(tmp.c_str(), final_path.c_str());
  PetscCallMPI(MPI_Bcast(&status, 1, MPI_INT, 0, comm));
  PetscCheck(status == 0, comm, PETSC_ERR_FILE_WRITE, "cannot rename %s to %s", tmp.c_str(),
             final_path.c_str());
  PetscFunctionReturn(0);
}

OutputWriter::OutputWriter(MPI_Comm comm, const Config &config) : comm_(comm), config_(config) {
  MPI_Comm_rank(comm_, &rank_);
}

OutputWriter::~OutputWriter() {
  if (steps_csv_) std::fclose(steps_csv_);
}

std::string OutputWriter::stepFile(std::int64_t step) const {
  return config_.output_dir + "/steps/" + stepName(step) + ".h5";
}

PetscErrorCode OutputWriter::setUp(const std::vector<OutputRecord> &history, std::int64_t restart_step) {
  PetscFunctionBeginUser;
  int status = 0;
  if (rank_ == 0) status = makeDirectory(config_.output_dir + "/steps");
  PetscCallMPI(MPI_Bcast(&status, 1, MPI_INT, 0, comm_));
  PetscCheck(status == 0, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "-output_dir %s: cannot create the directory", config_.output_dir.c_str());
  // a restart into another -output_dir has none of the earlier step files: index only those present
  for (const auto &h : history) {
    FILE *f = h.step <= restart_step ? std::fopen(stepFile(h.step).c_str(), "rb") : nullptr;
    if (f) {
      std::fclose(f);
      history_.push_back(h);
    }
  }
  if (rank_ != 0) PetscFunctionReturn(0);
  const std::string csv = config_.output_dir + "/steps.csv";
  const char *header = "step,time,dt,picard_its,visc_its,ppe_its,max_speed,wall_seconds,picard_residual,"
                       "surface_islands,contact_particles,contact_fx,contact_fy,contact_fz,retries\n";
  if (restart_step >= 0) {
    // keep the rows up to the restart step (a later, interrupted continuation is discarded)
    std::ifstream in(csv);
    std::string line, kept = header;
    std::getline(in, line);
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      if (std::stoll(line.substr(0, line.find(','))) > restart_step) break;
      kept += line + "\n";
    }
    PetscCall(writeTextFileAtomically(csv, kept));
    steps_csv_ = std::fopen(csv.c_str(), "a");
  } else {
    steps_csv_ = std::fopen(csv.c_str(), "w");
    if (steps_csv_) std::fputs(header, steps_csv_);
  }
  PetscCheck(steps_csv_, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "cannot open %s", csv.c_str());
  PetscFunctionReturn(0);
}

PetscErrorCode OutputWriter::appendStepRow(const StepRow &r) {
  PetscFunctionBeginUser;
  if (rank_ != 0) PetscFunctionReturn(0);
  std::fprintf(steps_csv_, "%lld,%.10g,%.6g,%d,%d,%d,%.6g,%.6g,%.3g,%lld,%lld,%.6g,%.6g,%.6g,%d\n",
               static_cast<long long>(r.step), r.time, r.dt, r.picard_its, r.visc_its, r.ppe_its, r.max_speed,
               r.wall_seconds, r.picard_residual, static_cast<long long>(r.surface_islands),
               static_cast<long long>(r.contact_particles), r.contact_force[0], r.contact_force[1],
               r.contact_force[2], r.retries);
  std::fflush(steps_csv_);
  PetscFunctionReturn(0);
}

PetscErrorCode OutputWriter::writeFields(const ParticleStore &store, int kind, int id, std::int64_t step,
                                         double time, double dt) {
  PetscFunctionBeginUser;
  const std::int64_t n = static_cast<std::int64_t>(store.numOwned());
  std::int64_t offset, total;
  PetscCall(globalOffset(comm_, n, &offset, &total));
  const std::string path = stepFile(step), tmp = path + ".tmp";
  {
    H5File file;
    PetscCall(file.create(comm_, tmp));
    PetscCall(writeAttribute(file.id(), "time", time));
    PetscCall(writeAttribute(file.id(), "step", step));
    PetscCall(writeAttribute(file.id(), "dt", dt));
    real_fields_.clear();
    for (const auto &f : store.realFields()) {
      if (!(f.flags & kOutput)) continue;
      real_fields_.emplace_back(f.name, f.ncomp);
      PetscCall(
          writeRows(file, file.id(), f.name, H5T_NATIVE_DOUBLE, f.data.data(), n, f.ncomp, offset, total));
    }
    std::vector<int> small(n);
    const std::int64_t *k = store.integer(kind);
    for (std::int64_t i = 0; i < n; ++i) small[i] = static_cast<int>(k[i]);
    PetscCall(writeRows(file, file.id(), "kind", H5T_NATIVE_INT32, small.data(), n, 1, offset, total));
    PetscCall(writeRows(file, file.id(), "id", H5T_NATIVE_INT64, store.integer(id), n, 1, offset, total));
    std::fill(small.begin(), small.end(), rank_);
    PetscCall(writeRows(file, file.id(), "rank", H5T_NATIVE_INT32, small.data(), n, 1, offset, total));
  }
  PetscCall(commitFile(comm_, tmp, path));
  while (!history_.empty() && history_.back().step >= step) history_.pop_back();
  history_.push_back({step, time, total});
  if (rank_ == 0) {
    PetscCall(writeIndex());
    PetscCall(writeXdmf());
  }
  PetscFunctionReturn(0);
}

PetscErrorCode OutputWriter::writeIndex() {
  PetscFunctionBeginUser;
  const std::string path = config_.output_dir + "/fields.h5", tmp = path + ".tmp";
  {
    H5File file;
    PetscCall(file.createSerial(tmp));
    PetscCall(writeAttribute(file.id(), "options", config_.effectiveOptionsText()));
    PetscCall(writeAttribute(file.id(), "dim", static_cast<std::int64_t>(config_.dim)));
    PetscCall(writeAttribute(file.id(), "version", std::string(GRANULAR_ISPH_VERSION)));
    hid_t steps = H5Gcreate2(file.id(), "steps", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (const auto &h : history_) {
      const std::string target = "steps/" + stepName(h.step) + ".h5";
      H5Lcreate_external(target.c_str(), "/", steps, stepName(h.step).c_str(), H5P_DEFAULT, H5P_DEFAULT);
    }
    H5Gclose(steps);
  }
  PetscCheck(std::rename(tmp.c_str(), path.c_str()) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE,
             "cannot rename %s", tmp.c_str());
  PetscFunctionReturn(0);
}

PetscErrorCode OutputWriter::writeXdmf() const {
  PetscFunctionBeginUser;
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n<Domain>\n"
    << "<Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  x.precision(17);
  for (const auto &h : history_) {
    const std::string where = "fields.h5:/steps/" + stepName(h.step) + "/";
    auto item = [&](const std::string &name, int ncomp, const char *type, int precision) {
      x << "    <DataItem Dimensions=\"" << h.count << (ncomp > 1 ? " " + std::to_string(ncomp) : "")
        << "\" NumberType=\"" << type << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << where
        << name << "</DataItem>\n";
    };
    x << "  <Grid Name=\"step_" << stepName(h.step) << "\" GridType=\"Uniform\">\n"
      << "   <Time Value=\"" << h.time << "\"/>\n"
      << "   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << h.count
      << "\" NodesPerElement=\"1\"/>\n"
      << "   <Geometry GeometryType=\"XYZ\">\n";
    item("position", 3, "Float", 8);
    x << "   </Geometry>\n";
    for (const auto &f : real_fields_) {
      if (f.first == "position") continue;
      x << "   <Attribute Name=\"" << f.first << "\" AttributeType=\""
        << (f.second == 3 ? "Vector" : "Scalar") << "\" Center=\"Node\">\n";
      item(f.first, f.second, "Float", 8);
      x << "   </Attribute>\n";
    }
    const std::pair<const char *, int> ints[] = {{"kind", 4}, {"id", 8}, {"rank", 4}};
    for (const auto &f : ints) {
      x << "   <Attribute Name=\"" << f.first << "\" AttributeType=\"Scalar\" Center=\"Node\">\n";
      item(f.first, 1, "Int", f.second);
      x << "   </Attribute>\n";
    }
    x << "  </Grid>\n";
  }
  x << "</Grid>\n</Domain>\n</Xdmf>\n";
  PetscCall(writeTextFileAtomically(config_.output_dir + "/fields.xmf", x.str()));
  PetscFunctionReturn(0);
}

} // namespace granular_isph
