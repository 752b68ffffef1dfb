#pragma once
// The run's configuration: every setting is a PETSc option, read once at start-up into this typed,
// validated struct. Modules read their options in PetscOptionsBegin blocks titled by module, so
// `-help` lists them grouped, each with its default and unit.
#include <petscsys.h>

#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace granular_isph {

using Vec3 = std::array<double, 3>;

enum class KernelType { WendlandC2, CubicSpline };
// Prescribed kinematics: moves particles by a given velocity field without solving any dynamics. It
// exists to exercise the particle machinery (halo, migration, repartition, output, restart).
// Isph (the default) solves the fully implicit ISPH step.
enum class Motion { Isph, None, Rotation, Uniform };
enum class ViscosityScheme { Implicit, Explicit };
enum class WallSlip { NoSlip, FreeSlip };
enum class FreeSurfaceMethod { Density, DivR, None };
enum class PpeLaplacian { Consistent, Morris };
// The pressure a wall particle w carries in the sums of fluid particle i (docs/theory.md 9.2):
// p_i + rho0 g . (x_w - x_i) (Hydrostatic), or the normal part of that plus the wall-tangential part of
// i's own pressure gradient, (I - n n) grad p_i . (x_w - x_i) (TangentExtrapolated).
enum class WallPressure { Hydrostatic, TangentExtrapolated };
// Matrix BoomerAMG (or any PC) is built from: the system matrix itself, or its nearest-pair surrogate
// (linear_system.hpp, nearestPairMatrix).
enum class PcMatrix { Full, Nearest };
// Initial guess of the viscous solve: v^n + dt times the predictor's acceleration (v* - v^n) / dt of the
// particle's last step, or v^n.
enum class ViscGuess { LastIncrement, Velocity };
enum class Rheology { Newtonian, Bingham, MohrCoulombBingham, MuI };
// How the yield term tau_y / gdot of bingham and mc_bingham is kept finite as gdot -> 0.
enum class YieldRegularisation { Papanastasiou, Cap };
// Density in the inertial number I = gdot d / sqrt(p / rho_I) of mu(I).
enum class InertialDensity { Grain, Bulk };
// Pairwise viscosity of the variable-viscosity Laplacian.
enum class ViscosityMean { Harmonic, Arithmetic };
// The viscous operator of a variable viscosity: div(nu grad v) alone (the paper's form) or with the
// rest of the deviatoric stress div(2 nu D) (docs/theory.md 10.3).
enum class ViscousStress { Full, Laplacian };
enum ParticleKind : int { kFluid = 0, kWall = 1, kStructure = 2 };

// One box primitive of the scene, as given by the options -<family>_box_<k>.
struct BoxPrimitive {
  enum class Family { Fluid, Wall, Solid };
  Family family = Family::Fluid;
  int index = 0;
  Vec3 lo{0, 0, 0}, hi{0, 0, 0};
  // Wall boxes: layers of wall particles outside the box on each listed face (xlo,xhi,ylo,yhi,zlo,zhi).
  int layers = 3;
  std::array<bool, 6> faces{true, true, true, true, true, true};
  int kind = kFluid;
  Vec3 velocity{0, 0, 0}; // initial velocity (fluid boxes); the fixed velocity of wall particles
  std::string name;       // a generated part's name (e.g. flume_wall); empty: the option's
  std::string optionName() const;
  std::string label() const { return name.empty() ? optionName() : name; }
};

// Parameters of the non-Newtonian rheologies (rheology.hpp); read only for the model in use.
struct RheologyParameters {
  double yield_stress = 50.0;      // tau_y of bingham [Pa]
  double cohesion = 0.0;           // c of mc_bingham and mu_i [Pa]
  double friction_angle = 30.0;    // phi' of mc_bingham [deg]
  double mu_s = 0.38;              // mu(I) static friction (Jop et al. 2006, glass beads) [-]
  double mu_d = 0.64;              // mu(I) limiting friction at large I [-]
  double inertial_I0 = 0.279;      // mu(I) I0 [-]
  double grain_diameter = 2.73e-4; // d_s [m] (the seed's sand, D50)
  double grain_density = 2650.0;   // rho_s [kg/m3]
  InertialDensity inertial_density = InertialDensity::Grain;
  YieldRegularisation yield_regularisation = YieldRegularisation::Papanastasiou;
  double papanastasiou_m = 1e4;   // [s]
  double shear_rate_min = 1e-6;   // gdot is taken as at least this [1/s]
  double shear_rate_radius = 3.0; // stencil radius of the velocity gradient in gdot [dx]
  double nu_max = 1e4;            // viscosity cap [m2/s]
  ViscosityMean viscosity_mean = ViscosityMean::Harmonic; // arithmetic for mu_i and mc_bingham
  ViscousStress viscous_stress = ViscousStress::Laplacian;
  PetscInt picard_max_it = 1;
  double picard_rtol = 1e-4;
};
// One cylinder primitive (3D), as given by the options -<family>_cylinder_<k>: fluid filling it, wall
// layers outside its curved surface (open ends: a pipe), or a solid rod of wall particles. The axis is
// parallel to x, y or z; -scene_rotate_deg turns it like every primitive.
struct CylinderPrimitive {
  enum class Family { Fluid, Wall, Solid };
  Family family = Family::Fluid;
  int index = 0;
  Vec3 start{0, 0, 0}; // centre of the end face with the smaller axial coordinate
  int axis = 0;        // 0, 1, 2: x, y, z
  double length = 0.0, radius = 0.0;
  int layers = 3; // wall cylinders: radial layers of wall particles outside the radius
  int kind = kFluid;
  Vec3 velocity{0, 0, 0}; // initial velocity (fluid cylinders)
  std::string optionName() const;
};
// Particle arrangement of cylinders: the dx lattice cut by the radius, or rings fitted to the circle.
enum class CylinderLattice { Cartesian, Rings };

struct Config {
  // Discretisation
  int dim = 2;
  double dx = 0.01;
  KernelType kernel = KernelType::WendlandC2;
  double h_over_dx = 1.5;
  double support_over_h = 2.0;
  // Time
  double t_end = 1.0;
  double dt = 1e-3;
  double cfl = 0.0; // 0: fixed dt; > 0: dt = min(-dt, cfl h / max speed)
  PetscInt max_steps = -1;
  double wall_time_limit = 0.0; // [s] of wall clock; 0: none (wall_clock_budget.hpp)
  PetscInt dt_retries = 3; // a step whose linear solve fails is redone from its start with dt/2, this often
  // Material
  Vec3 gravity{0, -9.81, 0};
  double rho = 1000.0;
  Rheology rheology = Rheology::Newtonian;
  double nu = 1e-6; // Newtonian viscosity, or the plastic viscosity nu0 of bingham / mc_bingham [m2/s]
  RheologyParameters rheo;
  // Prescribed kinematics
  Motion motion = Motion::Isph;
  Vec3 motion_center{0, 0, 0};
  double motion_omega = 0.0;
  Vec3 motion_velocity{0, 0, 0};
  // ISPH step
  ViscosityScheme viscosity_scheme = ViscosityScheme::Implicit;
  WallSlip wall_slip = WallSlip::NoSlip;
  double wall_beta_max = 10.0;
  double ppe_density_relaxation = 0.0;
  double ppe_mean_pressure = 0.0; // [Pa] mean pressure of a closed domain
  PpeLaplacian ppe_laplacian = PpeLaplacian::Consistent;
  WallPressure wall_pressure = WallPressure::Hydrostatic;
  // gradient correction only where the moment matrix's eigenvalue ratio reaches this (0: where it is
  // invertible; docs/theory.md 3)
  double correction_min_conditioning = 0.0;
  PcMatrix visc_pc_matrix = PcMatrix::Nearest;
  ViscGuess visc_guess = ViscGuess::LastIncrement;
  PcMatrix ppe_pc_matrix = PcMatrix::Nearest;
  double visc_pc_matrix_threshold = 0.4;
  double ppe_pc_matrix_threshold = 0.4;
  // 0.05 ~ nu dt/dx^2 = 7 on a 3D lattice; the block Jacobi-CG still paid at a margin of 0.036 on the
  // sloshing tank (docs/performance.md round 5)
  double visc_jacobi_margin = 0.05;
  // the matrix-free Jacobi sweeps (viscous_jacobi.hpp) take a constant viscosity's system while its rows
  // have this margin: one sweep then takes two digits off the error (docs/performance.md session 27)
  double visc_matrix_free_margin = 0.99;
  // the block solve's preconditioner: SSOR by Eisenstat's trick (0.6 of Jacobi's iterations at the same
  // cost an iteration, docs/performance.md session 6) or Jacobi
  bool visc_block_ssor = true;
  double visc_block_ssor_omega = 0.0; // 0: from the dominance margin (ssorRelaxation)
  PetscInt visc_pc_reuse = 10;        // steps one preconditioner serves (1: rebuilt every step)
  PetscInt ppe_pc_reuse = 10;
  double visc_pc_reuse_growth = 1.5;
  double ppe_pc_reuse_growth = 1.5;
  FreeSurfaceMethod free_surface_method = FreeSurfaceMethod::Density;
  double free_surface_threshold = 0.9;
  double free_surface_hysteresis = 0.02; // a flagged particle stays flagged below threshold (1 + this)
  // fluid pairs closer than this many dx anchor a group to a free-surface particle (anchorIslands); 0:
  // every pair of the support
  double free_surface_link_distance = 2.0;
  double shifting_coefficient = 2.0;
  double shifting_max = 0.1;
  double explicit_growth_limit = 10.0;
  double speed_limit = -1.0; // [m/s]; < 0: 10 sqrt(2 |g| L) + 10, L the domain diagonal
  // Domain and decomposition
  bool domain_given = false;
  Vec3 domain_lo{0, 0, 0}, domain_hi{0, 0, 0};
  std::array<bool, 3> periodic{false, false, false};
  double repartition_threshold = 1.2;
  PetscBool balance_fluid = PETSC_TRUE; // partition balances the fluid particles too (docs/theory.md)
  // Scene
  std::vector<BoxPrimitive> boxes;
  std::vector<CylinderPrimitive> cylinders;
  CylinderLattice cylinder_lattice = CylinderLattice::Rings;
  std::string scene_file;
  double rotate_deg = 0.0;
  Vec3 rotate_origin{0, 0, 0};
  Vec3 rotate_axis{0, 0, 1};
  // Output and logging
  std::string output_dir = "output";
  double output_interval = 0.1;
  PetscBool output_wall_force = PETSC_FALSE;
  double checkpoint_interval = 0.0;
  std::string restart_file;
  PetscInt log_interval = 10;
  PetscBool check_unused_options = PETSC_TRUE;
  std::string case_file;
  // -help was given: every conditional option is read too, so that -help lists all of them.
  bool help = false;

  double h() const { return h_over_dx * dx; }
  double support() const { return support_over_h * h(); }
  double gravityMagnitude() const {
    return std::sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2]);
  }
  // Particle mass of a lattice particle [kg] (per metre of depth in 2D).
  double particleMass() const;

  // Every option of ours in effect, "-name value", in the order read.
  std::vector<std::pair<std::string, std::string>> effective;
  void record(const std::string &name, const std::string &value);
  std::string effectiveOptionsText() const;
};

// Reads and validates every option of ours. An invalid value is a PETSC_ERR_USER_INPUT error whose
// message names the option, the value and what is allowed.
PetscErrorCode configFromOptions(MPI_Comm comm, Config *config);

// Stops with one line naming the first option nobody read (PETSc's options-left list), with the
// nearest option name of ours as a hint. PETSc reads some solver options only when the preconditioner
// is set up in the first solve (the inner solvers of composite preconditioners: -visc_sub_pc_type of
// bjacobi or asm, -ppe_mg_levels_ksp_type of gamg, ...), so the check runs twice: before anything is
// written, for every option but those (SolverOptions::Deferred), and after the first step, for all
// (SolverOptions::Checked).
enum class SolverOptions { Deferred, Checked };
PetscErrorCode checkUnusedOptions(const Config &config, SolverOptions solver_options);

// Reading of the ISPH step options; in solver_options.cpp.
PetscErrorCode solverOptionsFromOptions(MPI_Comm comm, Config *config);

// Reading of the scene options (domain, periodicity, primitives, rotation, import); in scene_options.cpp.
PetscErrorCode sceneOptionsFromOptions(MPI_Comm comm, Config *config);

// Helpers shared by the option readers: read, record the effective value, check.
struct OptionContext {
  PetscOptionItems *items;
  Config *config;
};
// Reads the flume scene options (-flume_angle and the dimensions) and, when -flume_angle is given,
// builds the flume's primitives and gravity; in flume_scene.cpp.
PetscErrorCode flumeSceneFromOptions(OptionContext ctx);
// Reads the rheology options (the model's parameters, regularisation, Picard) inside the material
// block; in rheology_options.cpp.
PetscErrorCode rheologyOptionsFromOptions(OptionContext ctx);
PetscErrorCode readReal(OptionContext ctx, const char *name, const char *help, double *value);
PetscErrorCode readInt(OptionContext ctx, const char *name, const char *help, PetscInt *value);
PetscErrorCode readBool(OptionContext ctx, const char *name, const char *help, PetscBool *value);
PetscErrorCode readString(OptionContext ctx, const char *name, const char *help, std::string *value);
// Reads a vector of exactly `count` reals; `set` tells whether the user gave it.
PetscErrorCode readRealVector(OptionContext ctx, const char *name, const char *help, int count,
                              double *values, PetscBool *set);
// Reads one of `names` (a null-terminated table) and returns its position.
PetscErrorCode readChoice(OptionContext ctx, const char *name, const char *help, const char *const *names,
                          int *choice);

std::string formatReal(double v);

// Checks that every comma-separated element of the option's raw value parses as the type, so a bad
// value stops with one line instead of PETSc's traceback.
enum class OptionValueType { Real, Int, Bool };
PetscErrorCode checkOptionParsable(const char *name, const char *help, OptionValueType type);

} // namespace granular_isph
