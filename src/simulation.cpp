#include "granular_isph/simulation.hpp"
#include "granular_isph/wall_fields.hpp"

#include "granular_isph/boundary.hpp"
#include "granular_isph/errors.hpp"
#include "granular_isph/logging.hpp"
#include "granular_isph/operators.hpp"
#include "granular_isph/scene.hpp"
#include "granular_isph/shifting.hpp"
#include "granular_isph/surface_islands.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_isph {

namespace {
// The projection under a body force is stable only for g dt^2 / dx below about 2.4, whatever the
// viscosity (docs/stability.md, "The time step under gravity"): sqrt(dx / |g|) keeps a factor 2.4.
// Infinite without gravity.
double bodyForceDtLimit(const Config &c) {
  const double g = c.gravityMagnitude();
  return g > 0 ? std::sqrt(c.dx / g) : std::numeric_limits<double>::infinity();
}

// The explicit viscous scheme's stable step for viscosity nu, about 0.125 h^2 / nu (infinite for nu = 0).
double explicitViscousDtLimit(const Config &c, double nu) {
  return nu > 0 ? 0.125 * c.h() * c.h() / nu : std::numeric_limits<double>::infinity();
}

// A step whose fastest particle gets this many times faster than any could is redone (rejectRunawayStep).
constexpr double kRunawayFactor = 4.0;

double speedOf(const double *v, std::size_t i) {
  return std::sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]);
}
} // namespace

Simulation::Simulation(MPI_Comm comm, Config config)
    : comm_(comm), config_(std::move(config)),
      kernel_(config_.kernel, config_.dim, config_.h(), config_.support_over_h),
      budget_(config_.wall_time_limit, MPI_Wtime()) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  fields_ = registerCoreFields(&store_);
  density_scale_ = latticeKernelSum(kernel_, config_.dx);
  laplacian_scale_ = latticeLaplacianScale(kernel_, config_.dx, 1e-4 * config_.h() * config_.h());
  wall_kernel_sum_ = latticeWallKernelSum(kernel_, config_.dx);
  rheology_ = makeRheologyModel(config_);
  anchor_ = store_.addReal("ppe_anchor", 1, kHalo);
  // the density a wall has with walls alone within its support, from the first (whole) search: the
  // base of the walls' written density (completeWallFields; walls have no pairs after that search)
  if (config_.motion == Motion::Isph) {
    wall_dry_density_ = store_.addReal("wall_dry_density", 1, kMigrate | kRestartOptional);
    wall_sums_ = store_.addReal("wall_sums", 3, kHalo); // completeWallFields
  }
  // checkpointed, so that a restart continues with the same guesses (bit for bit); a checkpoint
  // without it restarts from the guess v^n
  if (config_.motion == Motion::Isph && config_.viscosity_scheme == ViscosityScheme::Implicit &&
      config_.visc_guess == ViscGuess::LastIncrement)
    // kHalo: the matrix-free viscous solve starts its ghosts from the same guess as their owners
    visc_rate_ = store_.addReal("viscous_rate", 3, kMigrate | kHalo | kRestartOptional);
  if (config_.output_wall_force) {
    // the output field is the mean force since the previous output (the impulse over the interval
    // divided by its length), so a momentum balance between outputs is exact in time; migrated and
    // checkpointed, as it accumulates over steps
    wall_force_ = store_.addReal("wall_force", 3, kMigrate | kOutput);
    wall_force_step_ = store_.addReal("wall_force_step", 3, kHalo);
  }
  PetscLogEventRegister("Rheology", PETSC_OBJECT_CLASSID, &rheology_event_);
}

PetscErrorCode Simulation::setFromOptions() {
  PetscFunctionBeginUser;
  if (solvers_ready_) PetscFunctionReturn(0);
  solvers_ready_ = true;
  if (config_.motion == Motion::Isph) {
    const bool coupled = rheology_->needsShearRate() && config_.rheo.viscous_stress == ViscousStress::Full &&
                         config_.viscosity_scheme == ViscosityScheme::Implicit;
    PetscCall(visc_.setUp(comm_, coupled, config_.visc_pc_matrix, config_.visc_pc_matrix_threshold,
                          config_.visc_jacobi_margin,
                          rheology_->needsShearRate() ? kNonlinearViscousRtol : kNewtonianViscousRtol));
    PetscCall(ppe_.setUp(comm_, config_.ppe_laplacian));
    ppe_.linearSolver().setPcMatrix(config_.ppe_pc_matrix, config_.ppe_pc_matrix_threshold);
    visc_.setReuse(config_.visc_pc_reuse, config_.visc_pc_reuse_growth);
    visc_.setBlockSsor(config_.visc_block_ssor, config_.visc_block_ssor_omega);
    visc_.setMatrixFree(config_.visc_matrix_free_margin,
                        [this] { return halo_.gatherReal(&store_, fields_.velocity_star); });
    ppe_.linearSolver().setReuse(config_.ppe_pc_reuse, config_.ppe_pc_reuse_growth);
  }
  PetscFunctionReturn(0);
}

Simulation::~Simulation() = default;

PetscErrorCode Simulation::setUp() {
  PetscFunctionBeginUser;
  PetscCall(setFromOptions());
  const LogStages &stages = logStages();
  PetscCall(PetscLogStagePush(stages.setup));
  std::vector<OutputRecord> history;
  PetscBool owner_known = PETSC_FALSE;
  const bool restarting = !config_.restart_file.empty();
  if (!restarting) {
    PetscCall(buildScene(comm_, &config_, &store_, fields_));
  } else if (!config_.domain_given) {
    PetscCall(readCheckpointDomain(comm_, config_.restart_file, &config_.domain_lo, &config_.domain_hi));
    config_.domain_given = true;
  }
  for (int a = 0; a < config_.dim; ++a) {
    const double length = config_.domain_hi[a] - config_.domain_lo[a];
    GISPH_INPUT_CHECK(
        !config_.periodic[a] || length >= 3.0 * config_.support(),
        "-periodic: direction %d has period %g m, which must be at least 3 kernel supports (%g m)", a, length,
        3.0 * config_.support());
  }
  domain_ = std::make_unique<Domain>(comm_, CellGrid(config_.dim, config_.domain_lo, config_.domain_hi,
                                                     config_.periodic, config_.support()));
  // The fluid particles carry the rows of both systems and most of a step's work; a scene whose walls
  // outnumber its fluid (a flume) would otherwise put the fluid on one rank and the walls on another.
  if (config_.balance_fluid) domain_->balanceAlso(fields_.kind, kFluid);
  if (restarting) {
    PetscCall(readCheckpoint(comm_, config_.restart_file, config_, &store_, domain_.get(), &clock_, &history,
                             &owner_known));
  } else {
    clock_.dt = config_.dt;
    clock_.next_output = 0.0;
    clock_.next_checkpoint = config_.checkpoint_interval;
  }
  PetscCall(decompose(owner_known));
  PetscCall(PetscLogStagePop());
  PetscCall(prepare());
  if (!restarting) PetscCall(checkOverlaps());
  if (!restarting && config_.motion == Motion::Isph) PetscCall(initialPressure());
  // files are touched only once the scene has passed every check
  output_ = std::make_unique<OutputWriter>(comm_, config_);
  PetscCall(output_->setUp(history, restarting ? clock_.step : -1));
  last_output_time_ =
      restarting && !output_->history().empty() ? output_->history().back().time : clock_.time;
  probes_ = std::make_unique<ProbeWriter>(comm_, structureProbeNames(config_));
  PetscCall(probes_->setUp(config_.output_dir, clock_.time, restarting));
  PetscCall(logStartup());
  // measured limit: g dt^2 / dx of about 2.4, dt of about 1.5 sqrt(dx / g)
  if (config_.cfl == 0 && config_.motion == Motion::Isph && config_.dt > 1.5 * bodyForceDtLimit(config_))
    PetscCall(PetscPrintf(comm_,
                          "warning: -dt %g s exceeds the body-force limit of about 1.5 sqrt(dx / |g|) = %g s "
                          "(docs/stability.md): the step may go unstable; -cfl > 0 keeps dt below "
                          "sqrt(dx / |g|)\n",
                          config_.dt, 1.5 * bodyForceDtLimit(config_)));
  if (!restarting) PetscCall(writeDue(false)); // the fields at t = 0
  interval_start_wall_ = MPI_Wtime();
  interval_start_step_ = clock_.step;
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::decompose(PetscBool owner_known) {
  PetscFunctionBeginUser;
  if (!owner_known) PetscCall(domain_->partition(store_, fields_.position));
  PetscCall(domain_->migrate(&store_, fields_.position, fields_.id, fields_.global_row, &migration_));
  if (migration_.lost > 0)
    PetscCall(PetscPrintf(comm_, "warning: %lld particle(s) lie outside the domain and were removed\n",
                          static_cast<long long>(migration_.lost)));
  PetscFunctionReturn(0);
}

void Simulation::recordWallDryDensity() {
  // summationDensity's sum with the wall neighbours only, in the same order: for a wall whose support
  // holds walls alone it is the same sum (the same terms; their order is the search's)
  const std::int64_t *kind = store_.integer(fields_.kind);
  const double *mass = store_.real(fields_.mass), w0 = kernel_.value(0.0);
  double *dry = store_.real(wall_dry_density_);
  for (std::size_t i = 0; i < store_.numOwned(); ++i) {
    if (kind[i] != kWall) continue;
    double rho = mass[i] * w0;
    for (auto k = neighbors_.begin(i); k < neighbors_.end(i); ++k)
      if (kind[neighbors_.j[k]] == kWall) rho += mass[neighbors_.j[k]] * neighbors_.w[k];
    dry[i] = rho / density_scale_;
  }
}

PetscErrorCode Simulation::checkOverlaps() const {
  PetscFunctionBeginUser;
  // Two particles closer than dx/4 are almost surely overlapping primitives (a block or cylinder inside
  // another, or wall layers inside a fluid block): they would double the density there.
  double closest = std::numeric_limits<double>::max();
  const double *x = store_.real(fields_.position);
  for (std::size_t i = 0; i < store_.numOwned(); ++i)
    for (auto k = neighbors_.begin(i); k < neighbors_.end(i); ++k) {
      const int j = neighbors_.j[k];
      double r2 = 0.0;
      for (int a = 0; a < 3; ++a) r2 += (x[3 * i + a] - x[3 * j + a]) * (x[3 * i + a] - x[3 * j + a]);
      closest = std::min(closest, std::sqrt(r2));
    }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &closest, 1, MPI_DOUBLE, MPI_MIN, comm_));
  GISPH_INPUT_CHECK(
      closest >= 0.25 * config_.dx,
      "scene: two particles are %g m apart, less than dx/4 = %g m: primitives overlap (a box or cylinder "
      "inside another, or wall layers inside a fluid block); make the primitives touch without overlapping",
      closest, 0.25 * config_.dx);
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::logStartup() const {
  PetscFunctionBeginUser;
  const std::int64_t mine = static_cast<std::int64_t>(store_.numOwned());
  std::vector<std::int64_t> per_rank(size_);
  PetscCallMPI(MPI_Gather(&mine, 1, MPI_INT64_T, per_rank.data(), 1, MPI_INT64_T, 0, comm_));
  std::int64_t kinds[3] = {0, 0, 0};
  for (std::size_t i = 0; i < store_.numOwned(); ++i) ++kinds[store_.integer(fields_.kind)[i]];
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, kinds, 3, MPI_INT64_T, MPI_SUM, comm_));
  if (rank_ != 0) PetscFunctionReturn(0);
  const auto &g = domain_->grid();
  std::string ranks_text;
  for (int r = 0; r < size_ && r < 16; ++r) ranks_text += (r ? " " : "") + std::to_string(per_rank[r]);
  if (size_ > 16) ranks_text += " ...";
  PetscCall(PetscPrintf(PETSC_COMM_SELF, "granular_isph %s: %d rank%s, case file %s\n", GRANULAR_ISPH_VERSION,
                        size_, size_ > 1 ? "s" : "",
                        config_.case_file.empty() ? "(none)" : config_.case_file.c_str()));
  PetscCall(
      PetscPrintf(PETSC_COMM_SELF,
                  "  particles %lld (fluid %lld, wall %lld, structure %lld); per rank: %s; imbalance %.3f\n",
                  static_cast<long long>(migration_.total), static_cast<long long>(kinds[0]),
                  static_cast<long long>(kinds[1]), static_cast<long long>(kinds[2]), ranks_text.c_str(),
                  migration_.imbalance));
  PetscCall(PetscPrintf(PETSC_COMM_SELF,
                        "  %dD, dx %g m, h %g m, support %g m, %s kernel; cells %d x %d x %d of %.4g m\n",
                        config_.dim, config_.dx, config_.h(), config_.support(),
                        config_.kernel == KernelType::WendlandC2 ? "Wendland C2" : "cubic spline",
                        g.counts()[0], g.counts()[1], g.counts()[2], g.edge()[0]));
  PetscCall(PetscPrintf(
      PETSC_COMM_SELF, "  domain [%g, %g] x [%g, %g]%s%s; output in %s/ (open fields.xmf in ParaView)\n",
      g.lo()[0], g.hi()[0], g.lo()[1], g.hi()[1],
      config_.dim == 3 ? (" x [" + formatReal(g.lo()[2]) + ", " + formatReal(g.hi()[2]) + "]").c_str() : "",
      config_.restart_file.empty() ? "" : (", restarted at step " + std::to_string(clock_.step)).c_str(),
      config_.output_dir.c_str()));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::prepare() {
  PetscFunctionBeginUser;
  const LogStages &stages = logStages();
  PetscCall(PetscLogStagePush(stages.halo));
  PetscCall(halo_.build(*domain_, &store_, fields_.position));
  PetscCall(PetscLogStagePop());
  PetscCall(PetscLogStagePush(stages.neighbours));
  // the summation density of each batch of rows as the search completes it (its pairs still in cache);
  // its time is the Neighbours stage's
  double *rho = store_.real(fields_.density);
  const double *mass = store_.real(fields_.mass), w0 = kernel_.value(0.0);
  // After the first search (which the overlap check, the dry densities and the first output read
  // whole), the walls get no pairs: their rows would serve only their own density and pressure, outputs,
  // which completeWallFields takes from the fluid's side when they are written (docs/theory.md 4). In a
  // 3D dam break of 400k particles those rows were 16 % of the pairs.
  walls_skipped_ = config_.motion == Motion::Isph && searched_;
  const char *searched = nullptr;
  if (walls_skipped_) {
    const std::int64_t *kind = store_.integer(fields_.kind);
    searched_rows_.resize(store_.numLocal());
    for (std::size_t i = 0; i < store_.numLocal(); ++i) searched_rows_[i] = kind[i] != kWall;
    searched = searched_rows_.data();
  }
  buildNeighborList(
      store_, fields_.position, kernel_, &domain_->grid(), &neighbors_,
      [&](std::size_t first, std::size_t end) {
        summationDensity(neighbors_, mass, w0, first, end, rho);
        // a wall's row is empty: its dry density until completeWallFields adds the fluid's part
        const double *dry = searched ? store_.real(wall_dry_density_) : nullptr;
        for (std::size_t i = first; i < end; ++i)
          rho[i] = dry && !searched[i] ? dry[i] : rho[i] / density_scale_;
      },
      searched);
  if (!searched_ && wall_dry_density_ >= 0) recordWallDryDensity();
  searched_ = true;
  PetscCall(PetscLogStagePop());
  PetscCall(PetscLogStagePush(stages.state));
  PetscCall(halo_.gatherReal(&store_, fields_.density));
  if (config_.motion == Motion::Isph) {
    surface_total_ = static_cast<std::int64_t>(
        detectFreeSurface(config_, neighbors_, store_, fields_, store_.real(fields_.free_surface)));
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &surface_total_, 1, MPI_INT64_T, MPI_SUM, comm_));
    PetscCall(halo_.gatherReal(&store_, fields_.free_surface));
    if (surface_total_ > 0) PetscCall(anchorIslands());
  }
  max_speed_ = maxSpeed();
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &max_speed_, 1, MPI_DOUBLE, MPI_MAX, comm_));
  PetscCheck(std::isfinite(max_speed_), comm_, PETSC_ERR_NOT_CONVERGED,
             "step %lld: a velocity is not finite: the flow diverged; the last good output is intact",
             static_cast<long long>(clock_.step));
  if (config_.motion == Motion::Isph) {
    double limit = config_.speed_limit;
    if (limit < 0) {
      double diagonal2 = 0.0, g2 = 0.0;
      for (int a = 0; a < config_.dim; ++a) {
        diagonal2 +=
            (config_.domain_hi[a] - config_.domain_lo[a]) * (config_.domain_hi[a] - config_.domain_lo[a]);
        g2 += config_.gravity[a] * config_.gravity[a];
      }
      limit = 10.0 * std::sqrt(2.0 * std::sqrt(g2) * std::sqrt(diagonal2)) + 10.0;
    }
    if (!(max_speed_ <= limit)) PetscCall(reportFastestParticle());
    if (!(max_speed_ <= limit) && config_.viscosity_scheme == ViscosityScheme::Explicit) {
      // a mu(I) viscosity falls as the shear rate grows, so an explicit run beyond its limit may grow
      // by less than -explicit_growth_limit a step and reach the speed limit first: name the cause
      double nu_max = 0.0;
      const double *nu = store_.real(fields_.viscosity);
      const std::int64_t *kind = store_.integer(fields_.kind);
      for (std::size_t i = 0; i < store_.numOwned(); ++i)
        if (kind[i] == kFluid) nu_max = std::max(nu_max, nu[i]);
      PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &nu_max, 1, MPI_DOUBLE, MPI_MAX, comm_));
      const double dt_limit = explicitViscousDtLimit(config_, nu_max);
      PetscCheck(
          !(clock_.dt > dt_limit), comm_, PETSC_ERR_NOT_CONVERGED,
          "step %lld: the explicit viscous step is unstable: the maximum speed %g m/s exceeds -speed_limit "
          "%g m/s, with dt = %g s above about 0.125 h^2/nu = %g s (largest viscosity nu = %g m2/s); the "
          "last good output is intact. Use -viscosity_scheme implicit or a smaller -dt",
          static_cast<long long>(clock_.step), max_speed_, limit, clock_.dt, dt_limit, nu_max);
    }
    PetscCheck(
        max_speed_ <= limit, comm_, PETSC_ERR_NOT_CONVERGED,
        "step %lld: the maximum speed %g m/s exceeds -speed_limit %g m/s: the flow diverged; the last good "
        "output is intact. Try a smaller -dt or -cfl",
        static_cast<long long>(clock_.step), max_speed_, limit);
  }
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::anchorIslands() {
  PetscFunctionBeginUser;
  // A group of fluid particles without a free-surface particle among them or their neighbours (a
  // few particles jammed in a wall corner, whose density counts the walls) is a floating
  // pure-Neumann block of the PPE: singular, and GMRES/BoomerAMG broke down on it (flume impact,
  // docs/theory.md 9.4). Its particles become free-surface particles. A local closure per round
  // (surface_islands.hpp), the ghosts' marks exchanged between rounds, until no rank finds more.
  double *anchored = store_.real(anchor_);
  std::fill(anchored, anchored + store_.numLocal(), 0.0);
  const std::int64_t *kind = store_.integer(fields_.kind);
  double *surface = store_.real(fields_.free_surface);
  // a link is a pair closer than -free_surface_link_distance (gradientFactor <= 0 and 0 beyond the
  // support, so 0 there links every pair)
  const double link = config_.free_surface_link_distance;
  const double min_link = link > 0.0 ? -kernel_.gradientFactor(link * config_.dx) : 0.0;
  for (;;) {
    std::int64_t added = static_cast<std::int64_t>(
        propagateAnchors(neighbors_, kind, surface, store_.numOwned(), min_link, anchored));
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &added, 1, MPI_INT64_T, MPI_SUM, comm_));
    if (added == 0) break;
    PetscCall(halo_.gatherReal(&store_, anchor_));
  }
  std::int64_t islands =
      static_cast<std::int64_t>(flagUnanchored(kind, store_.numOwned(), anchored, surface));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &islands, 1, MPI_INT64_T, MPI_SUM, comm_));
  island_particles_ = islands;
  if (islands > 0) {
    surface_total_ += islands;
    PetscCall(halo_.gatherReal(&store_, fields_.free_surface));
  }
  PetscFunctionReturn(0);
}

double Simulation::maxSpeed() const {
  double vmax = 0.0;
  const double *v = store_.real(fields_.velocity);
  for (std::size_t i = 0; i < store_.numOwned(); ++i) {
    const double s = speedOf(v, i);
    vmax = std::isnan(s) ? s : std::max(vmax, s);
  }
  return vmax;
}

PetscErrorCode Simulation::reportFastestParticle() const {
  PetscFunctionBeginUser;
  const double *v = store_.real(fields_.velocity);
  struct {
    double speed;
    int rank;
  } mine{-1.0, rank_}, fastest{-1.0, 0};
  std::size_t k = 0;
  for (std::size_t i = 0; i < store_.numOwned(); ++i) {
    const double s = speedOf(v, i);
    if (s > mine.speed) {
      mine.speed = s;
      k = i;
    }
  }
  PetscCallMPI(MPI_Allreduce(&mine, &fastest, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm_));
  if (fastest.rank != rank_ || mine.speed < 0) PetscFunctionReturn(0);
  const double *x = store_.real(fields_.position);
  double nearest = std::numeric_limits<double>::infinity();
  for (std::int64_t e = neighbors_.begin(k); e < neighbors_.end(k); ++e) {
    const std::size_t j = static_cast<std::size_t>(neighbors_.j[e]);
    double r2 = 0.0;
    for (int a = 0; a < 3; ++a) r2 += (x[3 * j + a] - x[3 * k + a]) * (x[3 * j + a] - x[3 * k + a]);
    nearest = std::min(nearest, std::sqrt(r2));
  }
  PetscCall(
      PetscPrintf(PETSC_COMM_SELF,
                  "  the fastest particle: id %lld, kind %lld, at (%g, %g, %g) m, %g m/s; pressure %g Pa, "
                  "density %g rho0, free surface %g, %lld neighbours, nearest at %g dx\n",
                  static_cast<long long>(store_.integer(fields_.id)[k]),
                  static_cast<long long>(store_.integer(fields_.kind)[k]), x[3 * k], x[3 * k + 1],
                  x[3 * k + 2], mine.speed, store_.real(fields_.pressure)[k],
                  store_.real(fields_.density)[k] / config_.rho, store_.real(fields_.free_surface)[k],
                  static_cast<long long>(neighbors_.count(k)), nearest / config_.dx));
  PetscFunctionReturn(0);
}

namespace {
// A time within this fraction of dt of a target (t_end, an output or checkpoint time) counts as reached.
// The clock sums dt step by step: after 1e5 steps of 0.02 s its round-off was 1.5e-9 s, above the
// 1e-9 dt used before, and the run took an extra step of 1.5e-9 s whose pressure (the PPE source goes
// as 1/dt) was 2.7 % of rho g H off. chooseDt lands on t_end with the same tolerance.
constexpr double kTimeTolerance = 1e-6;

void prescribedVelocity(const Config &c, const double *x, double *v) {
  v[0] = v[1] = v[2] = 0.0;
  if (c.motion == Motion::Rotation) {
    v[0] = -c.motion_omega * (x[1] - c.motion_center[1]);
    v[1] = c.motion_omega * (x[0] - c.motion_center[0]);
  } else if (c.motion == Motion::Uniform) {
    for (int a = 0; a < c.dim; ++a) v[a] = c.motion_velocity[a];
  }
}
} // namespace

double Simulation::chooseDt() const {
  double dt = config_.dt;
  if (config_.cfl > 0 && max_speed_ > 0) dt = std::min(dt, config_.cfl * config_.h() / max_speed_);
  if (config_.cfl > 0 && config_.motion == Motion::Isph) dt = std::min(dt, bodyForceDtLimit(config_));
  // land on t_end: shorten the last step, unless it differs from dt only by rounding. Between one and
  // two steps before the end, take half the remainder: a last step of a small fraction of dt made the
  // PPE source (the density term goes as 1/dt^2) blow up, -1.5e5 Pa at the last output of the dam break
  // (dt 6.7e-5 s after 2.5e-4 s steps; docs/theory.md 9.9).
  const double remaining = config_.t_end - clock_.time;
  if (remaining < dt * (1.0 - kTimeTolerance))
    dt = std::max(remaining, 1e-12 * dt);
  else if (remaining > dt * (1.0 + kTimeTolerance) && remaining < 2.0 * dt * (1.0 - kTimeTolerance))
    dt = 0.5 * remaining;
  return dt;
}

PetscErrorCode Simulation::isphContext(IsphContext *ctx, PetscInt *nlocal, bool old_pressure_gradient) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(stepEvents().context, 0, 0, 0, 0));
  ctx->config = &config_;
  ctx->store = &store_;
  ctx->f = &fields_;
  ctx->pairs = &neighbors_;
  ctx->kernel = &kernel_;
  ctx->volume = std::pow(config_.dx, config_.dim);
  ctx->eta2 = 1e-4 * config_.h() * config_.h();
  ctx->laplacian_scale = laplacian_scale_;
  ctx->step = clock_.step + 1; // the step being computed
  std::vector<char> fluid(store_.numOwned());
  ctx->fluid.clear();
  const std::int64_t *kind = store_.integer(fields_.kind);
  for (std::size_t i = 0; i < store_.numOwned(); ++i) {
    fluid[i] = kind[i] == kFluid;
    if (fluid[i]) ctx->fluid.push_back(i);
  }
  // the rows the fluid particles had in the last step's systems (carried through the migration), so a
  // preconditioner can be reused across the renumbering
  ctx->rows_before.clear();
  if (rows_numbered_) {
    const std::int64_t *before = store_.integer(fields_.fluid_row);
    for (std::size_t i : ctx->fluid) ctx->rows_before.push_back(static_cast<PetscInt>(before[i]));
  }
  PetscCall(numberSelectedRows(comm_, fluid, fields_.fluid_row, &store_, &halo_, nlocal));
  rows_numbered_ = true;
  std::vector<double> volume(store_.numLocal(), ctx->volume);
  OperatorContext op{config_.dim,   &neighbors_, store_.real(fields_.position),
                     volume.data(), config_.h(), config_.correction_min_conditioning};
  std::size_t singular = 0;
  if (old_pressure_gradient)
    correctionsAndOldPressureGradient(ctx, op, &correction_, &singular);
  else
    correctionMatrices(op, &correction_, &singular, &ctx->fluid);
  ctx->L = correction_.data();
  PetscCall(PetscLogEventEnd(stepEvents().context, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::initialPressure() {
  PetscFunctionBeginUser;
  // p^0: the projection of v^0 + dt g without viscosity, so that the first predictor already carries
  // the pressure gradient (hydrostatic in a fluid at rest)
  IsphContext ctx;
  PetscInt nlocal = 0;
  PetscCall(isphContext(&ctx, &nlocal));
  const double dt = config_.dt;
  double *vs = store_.real(fields_.velocity_star), *p = store_.real(fields_.pressure);
  const double *v = store_.real(fields_.velocity);
  for (std::size_t i = 0; i < store_.numOwned(); ++i) {
    for (int d = 0; d < 3; ++d)
      vs[3 * i + d] = v[3 * i + d] + (d < config_.dim ? dt * config_.gravity[d] : 0.0);
    p[i] = 0.0;
  }
  PetscCall(pressureSolve(ctx, dt, nlocal));
  interpolateWallPressure(ctx);
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::pressureSolve(const IsphContext &ctx, double dt, PetscInt nlocal) {
  PetscFunctionBeginUser;
  PetscCall(halo_.gatherReal(&store_, fields_.velocity_star));
  setSurfacePressure(ctx);
  // the shifting reads the neighbours' surface normals: ghosts need this step's
  if (surface_total_ > 0) PetscCall(halo_.gatherReal(&store_, fields_.surface_normal));
  PetscCall(halo_.gatherReal(&store_, fields_.pressure));
  PetscCall(PetscLogEventBegin(stepEvents().pressure_solve, 0, 0, 0, 0));
  PetscCall(ppe_.solve(ctx, dt, nlocal, surface_total_, &ppe_report_));
  PetscCall(PetscLogEventEnd(stepEvents().pressure_solve, 0, 0, 0, 0));
  PetscCall(halo_.gatherReal(&store_, fields_.pressure));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::checkExplicitGrowth(const IsphContext &ctx, double dt) const {
  PetscFunctionBeginUser;
  // the explicit scheme is unstable above about 0.125 h^2 / nu: detect the blow-up in its first steps
  // the largest speeds before and after the predictor, and the largest viscosity of the step: with a
  // rheology the viscosity is a field, and the cap -nu_max, not -nu, sets the limit at rest
  double maxima[3] = {0.0, 0.0, 0.0};
  const double *v = store_.real(fields_.velocity), *vs = store_.real(fields_.velocity_star);
  const double *nu = store_.real(fields_.viscosity);
  for (std::size_t i : ctx.fluid) {
    maxima[2] = std::max(maxima[2], nu[i]);
    double a = 0, b = 0;
    for (int d = 0; d < 3; ++d) {
      a += v[3 * i + d] * v[3 * i + d];
      b += vs[3 * i + d] * vs[3 * i + d];
    }
    maxima[0] = std::max(maxima[0], std::sqrt(a));
    maxima[1] = std::isfinite(b) ? std::max(maxima[1], std::sqrt(b)) : INFINITY;
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, maxima, 3, MPI_DOUBLE, MPI_MAX, comm_));
  const double nu_max = maxima[2];
  const double reference = maxima[0] + config_.gravityMagnitude() * dt + 1e-300;
  PetscCheck(
      std::isfinite(maxima[1]) && maxima[1] <= config_.explicit_growth_limit * reference, comm_,
      PETSC_ERR_NOT_CONVERGED,
      "step %lld: the explicit viscous step is unstable: the maximum speed grew from %g to %g m/s in one "
      "step "
      "(more than -explicit_growth_limit %g); the largest viscosity is nu = %g m2/s, nu dt/dx^2 = %g, while "
      "explicit viscosity needs dt <= about 0.125 h^2/nu = %g s. Use -viscosity_scheme implicit or a "
      "smaller -dt",
      ctx.step, maxima[0], maxima[1], config_.explicit_growth_limit, nu_max,
      nu_max * dt / (config_.dx * config_.dx), explicitViscousDtLimit(config_, nu_max));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::rejectRunawayStep(const IsphContext &ctx, double dt) const {
  PetscFunctionBeginUser;
  if (config_.cfl <= 0) PetscFunctionReturn(0); // a fixed dt is the user's: the speed limit stops the run
  // In one step a particle gains at most g dt from the body force, and an impact or a jet redistributes
  // the speeds that are there: a particle more than 4 times faster than the fastest one was plus g dt,
  // and fast enough to break the CFL bound that chose dt, is a runaway. The 2D flume at dx 5 mm
  // (mc_bingham, 45 deg) had a sprayed particle go from 3.5 to 177 m/s in one step at t = 1.026 s; a run
  // perturbed at 1.021 s passed the same time without it: a state-dependent event, which the retry
  // with a smaller step avoids, like the pressure breakdowns the retry was made for. A runaway whose
  // gain grows with dt (a force: the 3D flume's 830/415/207/104 m/s at dt..dt/8) still stops the run
  // after the retries, on the speed limit (docs/validation.md).
  const double *v = store_.real(fields_.velocity);
  double fastest = 0.0;
  for (std::size_t i : ctx.fluid) {
    const double s = speedOf(v, i);
    fastest = std::isfinite(s) ? std::max(fastest, s) : INFINITY;
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &fastest, 1, MPI_DOUBLE, MPI_MAX, comm_));
  const double reachable = max_speed_ + config_.gravityMagnitude() * dt;
  const bool runaway = fastest > kRunawayFactor * reachable && fastest * dt > config_.cfl * config_.h();
  if (runaway) PetscCall(reportFastestParticle());
  PetscCheck(!runaway, comm_, kSolveFailed,
             "step %lld: the fastest particle reached %g m/s in one step, more than %.0f times the %g m/s "
             "(fastest before the step + g dt) it could reach",
             ctx.step, fastest, kRunawayFactor, reachable);
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::isphStep(double dt) {
  PetscFunctionBeginUser;
  IsphContext ctx;
  PetscInt nlocal = 0;
  PetscCall(isphContext(&ctx, &nlocal, true));
  // 1a. viscous predictor
  PetscCall(viscousPredict(&ctx, dt, nlocal));
  if (config_.viscosity_scheme == ViscosityScheme::Explicit) PetscCall(checkExplicitGrowth(ctx, dt));
  // 1b. pressure Poisson equation for p^{n+1} from v^ = v* + dt grad p^n / rho0, and projection
  removeOldPressureGradient(ctx, dt);
  PetscCall(pressureSolve(ctx, dt, nlocal));
  const bool shifting = config_.shifting_coefficient > 0;
  std::vector<ShiftSums> shift_sums;
  PetscCall(PetscLogEventBegin(stepEvents().correct, 0, 0, 0, 0));
  correctVelocity(ctx, dt, shifting ? &shift_sums : nullptr);
  PetscCall(PetscLogEventEnd(stepEvents().correct, 0, 0, 0, 0));
  double contact[4] = {0.0, 0.0, 0.0, 0.0}; // impulse on the walls, then the particle count
  PetscCall(PetscLogEventBegin(stepEvents().contact, 0, 0, 0, 0));
  contact[3] = static_cast<double>(enforceWallContact(ctx, contact));
  PetscCall(PetscLogEventEnd(stepEvents().contact, 0, 0, 0, 0));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, contact, 4, MPI_DOUBLE, MPI_SUM, comm_));
  contact_particles_ = static_cast<std::int64_t>(contact[3]);
  for (int a = 0; a < 3; ++a) contact_force_[a] = contact[a] / dt;
  PetscCall(rejectRunawayStep(ctx, dt));
  // 1c. positions, with particle shifting
  std::vector<double> shift;
  PetscCall(PetscLogEventBegin(stepEvents().shifting, 0, 0, 0, 0));
  if (shifting) shiftParticles(ctx, dt, shift_sums, &shift);
  PetscCall(PetscLogEventEnd(stepEvents().shifting, 0, 0, 0, 0));
  double *x = store_.real(fields_.position);
  const double *v = store_.real(fields_.velocity);
  for (std::size_t i : ctx.fluid)
    for (int a = 0; a < config_.dim; ++a)
      x[3 * i + a] += dt * v[3 * i + a] + (shift.empty() ? 0.0 : shift[3 * i + a]);
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::move() {
  PetscFunctionBeginUser;
  const double dt = chooseDt();
  retries_ = 0;
  const int retries = config_.motion == Motion::Isph ? static_cast<int>(config_.dt_retries) : 0;
  if (retries == 0) {
    PetscCall(moveBy(dt));
    PetscFunctionReturn(0);
  }
  // A failed solve is raised after the KSP returned, so every PETSc object is consistent and the step
  // can be redone from its start: the particle fields (owned and ghosts; the pair list and the halo
  // are built after the motion) are all the state a step reads. A smaller dt makes both systems
  // better conditioned (the pressure breakdowns of the flume impact were state-dependent: a restart a
  // few steps earlier passed the same step, docs/validation.md).
  step_start_real_ = store_.realFields();
  step_start_int_ = store_.intFields();
  for (int attempt = 0;; ++attempt) {
    const double attempt_dt = std::ldexp(dt, -attempt);
    const PetscErrorCode ierr = moveBy(attempt_dt);
    if (ierr != kSolveFailed) {
      PetscCall(ierr);
      break;
    }
    if (attempt == retries) {
      PetscCall(PetscPrintf(comm_, "step %lld failed with dt = %g s after %d retr%s (-dt_retries %d)\n",
                            static_cast<long long>(clock_.step + 1), attempt_dt, attempt,
                            attempt == 1 ? "y" : "ies", retries));
      PetscCall(ierr);
    }
    PetscCall(PetscPrintf(
        comm_, "warning: %s\n  the step is redone from its start with dt = %g s (retry %d of %d)\n",
        lastInputErrorMessage(), 0.5 * attempt_dt, attempt + 1, retries));
    store_.realFields() = step_start_real_;
    store_.intFields() = step_start_int_;
    visc_.discardPreconditioners();
    ppe_.linearSolver().discardPreconditioner();
    ++retries_;
  }
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::moveBy(double dt) {
  PetscFunctionBeginUser;
  clock_.dt = dt;
  if (config_.motion == Motion::Isph) {
    PetscCall(isphStep(dt));
  } else if (config_.motion != Motion::None) {
    double *x = store_.real(fields_.position), *v = store_.real(fields_.velocity);
    const std::int64_t *kind = store_.integer(fields_.kind);
    for (std::size_t i = 0; i < store_.numOwned(); ++i) {
      if (kind[i] != kFluid) continue;
      // explicit midpoint rule
      double v0[3], mid[3];
      prescribedVelocity(config_, &x[3 * i], v0);
      for (int a = 0; a < 3; ++a) mid[a] = x[3 * i + a] + 0.5 * dt * v0[a];
      prescribedVelocity(config_, mid, &v[3 * i]);
      for (int a = 0; a < config_.dim; ++a) x[3 * i + a] += dt * v[3 * i + a];
      prescribedVelocity(config_, &x[3 * i], &v[3 * i]);
    }
  }
  clock_.time += dt;
  ++clock_.step;
  PetscFunctionReturn(0);
}

bool Simulation::finished() const {
  if (out_of_time_) return true;
  if (config_.max_steps >= 0 && clock_.step >= config_.max_steps) return true;
  return clock_.time >= config_.t_end - kTimeTolerance * config_.dt;
}

PetscErrorCode Simulation::step() {
  PetscFunctionBeginUser;
  const LogStages &stages = logStages();
  step_start_wall_ = MPI_Wtime();
  // 1. motion
  PetscCall(PetscLogStagePush(stages.motion));
  PetscCall(move());
  PetscCall(PetscLogStagePop());
  // 2. migrate, and repartition when the load is out of balance
  PetscCall(PetscLogStagePush(stages.migrate));
  PetscCall(domain_->migrate(&store_, fields_.position, fields_.id, fields_.global_row, &migration_));
  if (migration_.lost > 0)
    PetscCall(PetscPrintf(comm_, "warning: step %lld: %lld particle(s) left the domain and were removed\n",
                          static_cast<long long>(clock_.step), static_cast<long long>(migration_.lost)));
  const double before = migration_.imbalance;
  PetscBool repartitioned = PETSC_FALSE;
  PetscCall(domain_->rebalanceIfNeeded(&store_, fields_.position, fields_.id, fields_.global_row,
                                       config_.repartition_threshold, &migration_, &repartitioned));
  if (repartitioned)
    PetscCall(PetscPrintf(comm_, "repartition at step %lld: imbalance %.3f > %.3f -> %.3f\n",
                          static_cast<long long>(clock_.step), before, config_.repartition_threshold,
                          migration_.imbalance));
  PetscCall(PetscLogStagePop());
  // 3-5. halo, neighbours, state
  PetscCall(prepare());
  // 6. observe. -wall_time_limit decides after this step's own writes, so the room it keeps covers only
  // what is still to come: the next step and the final writes (a run that ends writes both)
  budget_.recordStep(MPI_Wtime() - step_start_wall_);
  PetscCall(appendStepRecords());
  PetscCall(writeDue(finished()));
  PetscCall(checkWallClock());
  if (out_of_time_) PetscCall(writeDue(true));
  PetscCall(logProgress(finished()));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::checkWallClock() {
  PetscFunctionBeginUser;
  if (!budget_.limited() || finished()) PetscFunctionReturn(0);
  // every rank's clock and writes differ a little: the run ends when any rank is out of room
  int out = budget_.roomForAnotherStep(MPI_Wtime()) ? 0 : 1;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &out, 1, MPI_INT, MPI_MAX, comm_));
  out_of_time_ = out != 0;
  if (out_of_time_) {
    stop_decided_after_ = budget_.elapsed(MPI_Wtime());
    stop_reserve_ = budget_.reserve();
  }
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::appendStepRecords() {
  PetscFunctionBeginUser;
  if (clock_.step == 0) PetscFunctionReturn(0);
  const LogStages &stages = logStages();
  PetscCall(PetscLogStagePush(stages.output));
  StepRow row;
  row.step = clock_.step;
  row.time = clock_.time;
  row.dt = clock_.dt;
  row.max_speed = max_speed_;
  row.picard_its = picard_report_.iterations;
  row.picard_residual = picard_report_.residual;
  row.surface_islands = island_particles_;
  row.contact_particles = contact_particles_;
  row.retries = retries_;
  for (int a = 0; a < 3; ++a) row.contact_force[a] = contact_force_[a];
  row.visc_its = static_cast<int>(visc_report_.iterations);
  row.ppe_its = static_cast<int>(ppe_report_.iterations);
  row.wall_seconds = MPI_Wtime() - step_start_wall_;
  PetscCall(output_->appendStepRow(row));
  if (probes_->size() > 0) {
    IsphContext ctx;
    ctx.config = &config_;
    ctx.store = &store_;
    ctx.f = &fields_;
    ctx.pairs = &neighbors_;
    ctx.kernel = &kernel_;
    std::vector<double> forces;
    structurePressureForces(ctx, wall_kernel_sum_, probes_->size(), &forces);
    PetscCall(probes_->append(clock_.time, forces));
  }
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::completeWallFields() {
  PetscFunctionBeginUser;
  if (!walls_skipped_ || wall_fields_step_ == clock_.step) PetscFunctionReturn(0);
  PetscCall(PetscLogEventBegin(stepEvents().wall_pressure, 0, 0, 0, 0));
  double *sums = store_.real(wall_sums_);
  wallSumsFromNeighbours(config_, neighbors_, store_, fields_, sums);
  PetscCall(halo_.scatterAddReal(&store_, wall_sums_));
  finishWallFields(store_, fields_, store_.real(wall_dry_density_), density_scale_, sums,
                   store_.real(fields_.density), store_.real(fields_.pressure));
  wall_fields_step_ = clock_.step;
  PetscCall(PetscLogEventEnd(stepEvents().wall_pressure, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::writeDue(bool at_end) {
  PetscFunctionBeginUser;
  const LogStages &stages = logStages();
  PetscCall(PetscLogStagePush(stages.output));
  const double eps = kTimeTolerance * config_.dt;
  const bool fields_due = clock_.time >= clock_.next_output - eps;
  const bool checkpoint_due = config_.checkpoint_interval > 0 && clock_.time >= clock_.next_checkpoint - eps;
  const bool fields_now = fields_due || (at_end && fields_step_ != clock_.step);
  const bool checkpoint_now =
      checkpoint_due || (at_end && clock_.step > 0 && checkpoint_step_ != clock_.step);
  if (fields_now || checkpoint_now) PetscCall(completeWallFields());
  if (fields_now) {
    const double start = MPI_Wtime();
    PetscCall(writeFieldsWithMeanWallForce());
    fields_step_ = clock_.step;
    budget_.recordOutput(MPI_Wtime() - start);
    if (config_.output_interval > 0)
      while (clock_.next_output <= clock_.time + eps) clock_.next_output += config_.output_interval;
  }
  if (checkpoint_now) {
    if (checkpoint_due)
      while (clock_.next_checkpoint <= clock_.time + eps)
        clock_.next_checkpoint += config_.checkpoint_interval;
    const double start = MPI_Wtime();
    PetscCall(writeCheckpoint(comm_, config_.output_dir + "/checkpoint.h5", config_, store_, *domain_, clock_,
                              output_->history()));
    checkpoint_step_ = clock_.step;
    budget_.recordCheckpoint(MPI_Wtime() - start);
  }
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::logProgress(bool at_end) {
  PetscFunctionBeginUser;
  if (clock_.step > 0 && (clock_.step % config_.log_interval == 0 || at_end)) {
    const double now = MPI_Wtime();
    const double per_step =
        (now - interval_start_wall_) / std::max<std::int64_t>(1, clock_.step - interval_start_step_);
    interval_start_wall_ = now;
    interval_start_step_ = clock_.step;
    ProgressLine p{clock_.step,      clock_.time,          clock_.dt, config_.t_end,
                   migration_.total, migration_.imbalance, per_step,  max_speed_};
    if (config_.motion == Motion::Isph) {
      p.visc_its = static_cast<long>(visc_report_.iterations);
      p.ppe_its = static_cast<long>(ppe_report_.iterations);
      p.visc_residual = visc_report_.residual;
      p.ppe_residual = ppe_report_.residual;
      p.picard_its = picard_report_.iterations;
      p.picard_residual = picard_report_.residual;
    }
    PetscCall(PetscPrintf(comm_, "%s\n", formatProgress(p).c_str()));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::writeFieldsWithMeanWallForce() {
  PetscFunctionBeginUser;
  double *wall = wall_force_ >= 0 ? store_.real(wall_force_) : nullptr;
  const double elapsed = clock_.time - last_output_time_;
  if (wall)
    for (std::size_t k = 0; k < 3 * store_.numOwned(); ++k) wall[k] = elapsed > 0 ? wall[k] / elapsed : 0.0;
  PetscCall(output_->writeFields(store_, fields_.kind, fields_.id, clock_.step, clock_.time, clock_.dt));
  if (wall) std::fill(wall, wall + 3 * store_.numLocal(), 0.0);
  last_output_time_ = clock_.time;
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::run() {
  PetscFunctionBeginUser;
  if (!finished()) PetscCall(step());
  // the solvers' options, some of which PETSc reads only at the first preconditioner set-up
  PetscCall(checkUnusedOptions(config_, SolverOptions::Checked));
  while (!finished()) PetscCall(step());
  if (out_of_time_) {
    PetscCall(
        PetscPrintf(comm_,
                    "stopped by -wall_time_limit %g s after %.2f s (decided after %.2f s, keeping %.2f s for "
                    "another step and the final writes): step %lld, t %.6g of %g s; fields in "
                    "%s/fields.xmf; continue with the same options and -restart %s/checkpoint.h5\n",
                    budget_.limit(), budget_.elapsed(MPI_Wtime()), stop_decided_after_, stop_reserve_,
                    static_cast<long long>(clock_.step), clock_.time, config_.t_end,
                    config_.output_dir.c_str(), config_.output_dir.c_str()));
    PetscFunctionReturn(0);
  }
  PetscCall(PetscPrintf(comm_,
                        "done: step %lld, t %.6g s; fields in %s/fields.xmf, checkpoint %s/checkpoint.h5\n",
                        static_cast<long long>(clock_.step), clock_.time, config_.output_dir.c_str(),
                        config_.output_dir.c_str()));
  PetscFunctionReturn(0);
}

} // namespace granular_isph
