#pragma once
// Field output per the contract of DESIGN.md:
//   <output_dir>/fields.h5        index: root attributes options, dim, version; /steps/<6-digit step> is
//                                 an HDF5 external link to the step file's root group
//   <output_dir>/steps/<step>.h5  one step, written collectively with hyperslabs: attributes time, step,
//                                 dt; datasets position, velocity, ..., kind, id, rank
//   <output_dir>/fields.xmf       XDMF temporal collection of Polyvertex grids over fields.h5
//   <output_dir>/steps.csv        one row per step
// Every file is written under a temporary name and renamed, so a crash never damages the last good
// one; steps.csv is appended line by line and cut back to the restart step on restart.
#include "granular_isph/config.hpp"
#include "granular_isph/particles.hpp"

#include <cstdio>
#include <string>
#include <vector>

namespace granular_isph {

struct OutputRecord {
  std::int64_t step = 0;
  double time = 0.0;
  std::int64_t count = 0; // particles written
};

struct StepRow {
  std::int64_t step = 0;
  double time = 0, dt = 0;
  int picard_its = 0, visc_its = 0, ppe_its = 0;
  double max_speed = 0, wall_seconds = 0;
  double picard_residual = 0;          // nonlinear residual before the last Picard solve (0: not measured)
  std::int64_t surface_islands = 0;    // particles flagged free-surface for want of one in their group
  std::int64_t contact_particles = 0;  // particles the wall-contact guard stopped
  double contact_force[3] = {0, 0, 0}; // the guard's force on the walls [N, per metre in 2D]
  int retries = 0;                     // times the step was redone with half the dt after a failed solve
};

class OutputWriter {
public:
  OutputWriter(MPI_Comm comm, const Config &config);
  ~OutputWriter();
  OutputWriter(const OutputWriter &) = delete;
  OutputWriter &operator=(const OutputWriter &) = delete;

  // Creates the output directory. On restart, keeps the history up to `restart_step` and cuts
  // steps.csv back to it.
  PetscErrorCode setUp(const std::vector<OutputRecord> &history, std::int64_t restart_step);
  // Writes one step file, then the index and the XDMF. Collective.
  PetscErrorCode writeFields(const ParticleStore &store, int kind, int id, std::int64_t step, double time,
                             double dt);
  PetscErrorCode appendStepRow(const StepRow &row);
  const std::vector<OutputRecord> &history() const { return history_; }
  std::string stepFile(std::int64_t step) const;

private:
  PetscErrorCode writeIndex();
  PetscErrorCode writeXdmf() const;

  MPI_Comm comm_;
  int rank_ = 0;
  const Config &config_;
  std::vector<OutputRecord> history_;
  std::vector<std::pair<std::string, int>> real_fields_; // name, ncomp of the step's datasets
  FILE *steps_csv_ = nullptr;
};

// Writes `path` atomically from rank 0: the text goes to path.tmp, which is then renamed.
PetscErrorCode writeTextFileAtomically(const std::string &path, const std::string &text);
// Creates the directory and its parents (mkdir -p); errors name -output_dir.
PetscErrorCode makeDirectory(const std::string &path);
// Renames tmp -> final on rank 0 after every rank has closed the file.
PetscErrorCode commitFile(MPI_Comm comm, const std::string &tmp, const std::string &final_path);
std::string stepName(std::int64_t step);

} // namespace granular_isph
