#pragma once
// One run: scene (or restart) -> decomposition -> time loop -> output. The step:
//   1. motion       the fully implicit ISPH step (viscous predictor, pressure Poisson equation,
//                   correction, shifting), or a prescribed velocity field (-motion rotation|uniform)
//   2. migrate      particles move to the owner of their cell; repartition when imbalanced
//   3. halo         ghosts of the adjacent cells, one PetscSF per rebuild
//   4. neighbours   one pair list for every operator of the step
//   5. state        density by summation
//   6. observe      progress line, steps.csv, fields, checkpoints
#include "granular_isph/checkpoint.hpp"
#include "granular_isph/config.hpp"
#include "granular_isph/domain.hpp"
#include "granular_isph/halo.hpp"
#include "granular_isph/kernel.hpp"
#include "granular_isph/neighbors.hpp"
#include "granular_isph/output.hpp"
#include "granular_isph/pressure_solver.hpp"
#include "granular_isph/probes.hpp"
#include "granular_isph/rheology.hpp"
#include "granular_isph/viscous_solver.hpp"
#include "granular_isph/wall_clock_budget.hpp"

#include <memory>

namespace granular_isph {

// The Picard iteration of the viscosity within the last step (rheologies with variable viscosity).
struct PicardReport {
  int iterations = 0;     // viscous solves; 0: constant viscosity, no iteration
  double residual = 0.0;  // nonlinear residual |b - A v*| / |b| before the last solve (0: one solve only)
  bool converged = false; // residual <= -visc_picard_rtol
};

class Simulation {
public:
  Simulation(MPI_Comm comm, Config config);
  ~Simulation();

  // Creates the solvers and reads their PETSc options (before the unused-option check).
  PetscErrorCode setFromOptions();
  // Builds the scene or reads the restart file, partitions, writes the initial output.
  PetscErrorCode setUp();
  // Runs the time loop to -t_end (or -max_steps).
  PetscErrorCode run();
  // One step of the loop (for tests).
  PetscErrorCode step();
  // t_end or -max_steps reached, or -wall_time_limit left no room for another step
  bool finished() const;

  const Config &config() const { return config_; }
  const ParticleStore &store() const { return store_; }
  ParticleStore &store() { return store_; }
  const CoreFields &fields() const { return fields_; }
  const Domain &domain() const { return *domain_; }
  Halo &halo() { return halo_; }
  const NeighborList &neighbors() const { return neighbors_; }
  const Kernel &kernel() const { return kernel_; }
  const Clock &clock() const { return clock_; }
  const MigrationStats &migrationStats() const { return migration_; }
  const ViscousSolver &viscousSolver() const { return visc_; }
  const PressureSolver &pressureSolver() const { return ppe_; }
  const ViscousReport &lastViscousReport() const { return visc_report_; }
  const SolveReport &lastPressureReport() const { return ppe_report_; }
  const PicardReport &lastPicardReport() const { return picard_report_; }
  // The context of the current state, for the ISPH operators (and tests); with old_pressure_gradient
  // also grad p^n (ctx->old_pressure_gradient, ctx->wall_neighbour), computed in the correction
  // matrices' pass over the pairs.
  PetscErrorCode isphContext(IsphContext *ctx, PetscInt *nlocal_rows, bool old_pressure_gradient = false);
  // The walls' density and pressure of the current state, from the fluid's side (wall_fields.hpp): the
  // pair list has no wall rows after the first search. Called before every write (and by tests);
  // collective.
  PetscErrorCode completeWallFields();

private:
  PetscErrorCode decompose(PetscBool owner_known);
  PetscErrorCode prepare();
  PetscErrorCode anchorIslands();
  PetscErrorCode move();
  PetscErrorCode moveBy(double dt);
  PetscErrorCode isphStep(double dt);
  // In simulation_viscous.cpp: the predictor with the rheology's viscosity (Picard).
  PetscErrorCode viscousPredict(IsphContext *ctx, double dt, PetscInt nlocal);
  PetscErrorCode updateViscosity(const IsphContext &ctx, const double *velocity);
  PetscErrorCode recordViscousRate(const IsphContext &ctx, double dt);
  PetscErrorCode recordWallForces(const IsphContext &ctx, double dt);
  PetscErrorCode checkExplicitGrowth(const IsphContext &ctx, double dt) const;
  // With -cfl: fails the step (kSolveFailed, so move() redoes it with dt/2) when a particle became
  // much faster in it than any particle could.
  PetscErrorCode rejectRunawayStep(const IsphContext &ctx, double dt) const;
  PetscErrorCode initialPressure();
  PetscErrorCode pressureSolve(const IsphContext &ctx, double dt, PetscInt nlocal);
  double chooseDt() const;
  // Step 6, observe, in three parts: the step's records, its writes and its progress line.
  PetscErrorCode appendStepRecords(); // steps.csv row and probes/<name>.csv
  // The fields and the checkpoint when due; at_end writes both whether due or not (once: a step that
  // already wrote them does not write them again).
  PetscErrorCode writeDue(bool at_end);
  PetscErrorCode logProgress(bool at_end);
  // Decides, on all ranks together, whether -wall_time_limit ends the run after this step.
  PetscErrorCode checkWallClock();
  // Writes the step's fields; the wall_force field becomes the mean force since the last output.
  PetscErrorCode writeFieldsWithMeanWallForce();
  PetscErrorCode logStartup() const;
  PetscErrorCode checkOverlaps() const;
  double maxSpeed() const;
  // Prints (on its owner) where the fastest particle is and what surrounds it: for a runaway step or a
  // run that stops on its speed, which part of the scene diverged (collective).
  PetscErrorCode reportFastestParticle() const;

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  Config config_;
  Kernel kernel_;
  ParticleStore store_;
  CoreFields fields_;
  std::unique_ptr<Domain> domain_;
  Halo halo_;
  NeighborList neighbors_;
  bool searched_ = false;           // the first, whole search is done
  void recordWallDryDensity();      // after the first search
  std::vector<char> searched_rows_; // per local particle: not a wall (buildNeighborList's searched)
  bool walls_skipped_ = false;      // the current pair list has no wall rows (completeWallFields)
  long long wall_fields_step_ = -1; // the step whose wall density and pressure completeWallFields gave
  int wall_sums_ = -1;              // field: completeWallFields' sums, 3 per local particle
  std::unique_ptr<OutputWriter> output_;
  std::unique_ptr<ProbeWriter> probes_;
  Clock clock_;
  MigrationStats migration_;
  ViscousSolver visc_;
  PressureSolver ppe_;
  std::unique_ptr<RheologyModel> rheology_;
  PetscLogEvent rheology_event_ = 0;
  PicardReport picard_report_;
  int wall_force_ = -1; // field: viscous impulse on wall particles since the last output (-output_wall_force)
  int visc_rate_ = -1;  // field: (v* - v^n) / dt of the particle's last step (-visc_guess)
  int wall_dry_density_ = -1; // field: a wall's density with walls alone in its support (prepare)
  int wall_force_step_ = -1;  // field: the viscous force on wall particles of this step
  double last_output_time_ = 0.0;
  ViscousReport visc_report_;
  SolveReport ppe_report_;
  std::vector<double> correction_;
  std::int64_t surface_total_ = 0;
  int anchor_ = -1;                     // field: reached from a free-surface particle (anchorIslands)
  std::int64_t island_particles_ = 0;   // particles flagged by anchorIslands this step
  std::int64_t contact_particles_ = 0;  // particles the contact guard stopped this step
  double contact_force_[3] = {0, 0, 0}; // the guard's force on the walls this step [N (per m in 2D)]
  double density_scale_ = 1.0;   // lattice kernel sum: summation density / this = rho0 in a full lattice
  double laplacian_scale_ = 1.0; // see latticeLaplacianScale
  double wall_kernel_sum_ = 0.0; // see latticeWallKernelSum (the probes' wetted test)
  double max_speed_ = 0.0;
  int retries_ = 0;                        // times this step was redone with half the dt (-dt_retries)
  std::vector<RealField> step_start_real_; // the fields at the start of the step, for a retry
  std::vector<IntField> step_start_int_;
  bool solvers_ready_ = false;
  bool rows_numbered_ = false; // fluid_row holds this run's numbering of the last step
  double interval_start_wall_ = 0.0;
  std::int64_t interval_start_step_ = 0;
  double step_start_wall_ = 0.0;
  WallClockBudget budget_;
  bool out_of_time_ = false;                             // -wall_time_limit ends the run after this step
  std::int64_t fields_step_ = -1, checkpoint_step_ = -1; // the steps last written
  double stop_decided_after_ = 0.0, stop_reserve_ = 0.0; // for the -wall_time_limit message
};

} // namespace granular_isph
