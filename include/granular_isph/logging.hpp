#pragma once
// Run log: the start-up summary, a progress line every -log_interval steps, and one PETSc log stage
// per phase of the step so that -log_view shows where the time goes.
#include <petscsys.h>

#include <cstdint>
#include <string>

namespace granular_isph {

struct LogStages {
  PetscLogStage setup, migrate, halo, neighbours, state, motion, output;
};
// Registers the stages once per process and returns them.
const LogStages &logStages();

// PETSc events of the passes over the pair list inside the Motion stage, so that -log_view splits the
// step's own assembly (docs/performance.md).
struct StepEvents {
  PetscLogEvent context, visc_rows, visc_jacobi, ppe_rows, correct, contact, wall_pressure, shifting;
  // the whole of a part, for what its inner events leave out
  PetscLogEvent visc_predict, visc_components, pressure_solve, wall_forces;
};
const StepEvents &stepEvents();

struct ProgressLine {
  std::int64_t step;
  double time, dt, t_end;
  std::int64_t particles;
  double imbalance;
  double seconds_per_step;
  double max_speed;
  // last step's solves (ISPH only; iterations < 0: no solve)
  long visc_its = -1, ppe_its = -1;
  double visc_residual = 0.0, ppe_residual = 0.0;
  int picard_its = 0; // 0: constant viscosity (no Picard line)
  double picard_residual = 0.0;
};
std::string formatProgress(const ProgressLine &p);
std::string formatDuration(double seconds);

} // namespace granular_isph
