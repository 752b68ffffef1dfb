#include "granular_isph/config.hpp"

#include "granular_isph/errors.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace granular_isph {

std::string formatReal(double v) {
  // the shortest of %.15g / %.17g that reads back as the same double
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void Config::record(const std::string &name, const std::string &value) {
  for (auto &e : effective)
    if (e.first == name) {
      e.second = value;
      return;
    }
  effective.emplace_back(name, value);
}

std::string Config::effectiveOptionsText() const {
  std::string text;
  for (const auto &e : effective) text += e.first + " " + e.second + "\n";
  return text;
}

double Config::particleMass() const {
  return rho * std::pow(dx, dim);
}

// PETSc stops with a traceback on a value it cannot parse; check the raw text first so the user gets
// one line naming the option. Each comma-separated element must be of the given type.
PetscErrorCode checkOptionParsable(const char *name, const char *help, OptionValueType type) {
  PetscFunctionBeginUser;
  char raw[PETSC_MAX_PATH_LEN];
  PetscBool set = PETSC_FALSE;
  PetscCall(PetscOptionsGetString(nullptr, nullptr, name, raw, sizeof raw, &set));
  if (!set) PetscFunctionReturn(0);
  std::string text = raw;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    const std::string token = text.substr(start, end - start);
    bool ok = !token.empty();
    if (ok && type == OptionValueType::Bool) {
      std::string t;
      for (char ch : token) t += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      ok = t == "1" || t == "0" || t == "true" || t == "false" || t == "yes" || t == "no" || t == "on" ||
           t == "off";
    } else if (ok) {
      char *stop = nullptr;
      if (type == OptionValueType::Real)
        std::strtod(token.c_str(), &stop);
      else
        std::strtoll(token.c_str(), &stop, 10);
      ok = stop && *stop == '\0';
    }
    GISPH_INPUT_CHECK(ok, "%s %s: '%s' is not %s (%s)", name, raw, token.c_str(),
                      type == OptionValueType::Real  ? "a number"
                      : type == OptionValueType::Int ? "an integer"
                                                     : "a boolean",
                      help);
    start = end + 1;
  }
  PetscFunctionReturn(0);
}

PetscErrorCode readReal(OptionContext ctx, const char *name, const char *help, double *value) {
  PetscOptionItems *PetscOptionsObject = ctx.items;
  PetscFunctionBeginUser;
  PetscCall(checkOptionParsable(name, help, OptionValueType::Real));
  PetscReal v = *value;
  PetscCall(PetscOptionsReal(name, help, nullptr, v, &v, nullptr));
  GISPH_INPUT_CHECK(std::isfinite(v), "%s %g: must be a finite number (%s)", name, static_cast<double>(v),
                    help);
  *value = v;
  ctx.config->record(name, formatReal(v));
  PetscFunctionReturn(0);
}

PetscErrorCode readInt(OptionContext ctx, const char *name, const char *help, PetscInt *value) {
  PetscOptionItems *PetscOptionsObject = ctx.items;
  PetscFunctionBeginUser;
  PetscCall(checkOptionParsable(name, help, OptionValueType::Int));
  PetscCall(PetscOptionsInt(name, help, nullptr, *value, value, nullptr));
  ctx.config->record(name, std::to_string(*value));
  PetscFunctionReturn(0);
}

PetscErrorCode readBool(OptionContext ctx, const char *name, const char *help, PetscBool *value) {
  PetscOptionItems *PetscOptionsObject = ctx.items;
  PetscFunctionBeginUser;
  PetscCall(checkOptionParsable(name, help, OptionValueType::Bool));
  PetscCall(PetscOptionsBool(name, help, nullptr, *value, value, nullptr));
  ctx.config->record(name, *value ? "true" : "false");
  PetscFunctionReturn(0);
}

PetscErrorCode readString(OptionContext ctx, const char *name, const char *help, std::string *value) {
  PetscOptionItems *PetscOptionsObject = ctx.items;
  PetscFunctionBeginUser;
  char buf[PETSC_MAX_PATH_LEN];
  PetscCall(PetscStrncpy(buf, value->c_str(), sizeof buf));
  PetscCall(PetscOptionsString(name, help, nullptr, buf, buf, sizeof buf, nullptr));
  *value = buf;
  ctx.config->record(name, value->empty() ? "\"\"" : *value);
  PetscFunctionReturn(0);
}

PetscErrorCode readRealVector(OptionContext ctx, const char *name, const char *help, int count,
                              double *values, PetscBool *set) {
  PetscOptionItems *PetscOptionsObject = ctx.items;
  PetscFunctionBeginUser;
  PetscCall(checkOptionParsable(name, help, OptionValueType::Real));
  PetscReal buf[16];
  PetscInt n = 16;
  for (int k = 0; k < count; ++k) buf[k] = values[k];
  PetscBool given = PETSC_FALSE;
  PetscCall(PetscOptionsRealArray(name, help, nullptr, buf, &n, &given));
  if (given) {
    GISPH_INPUT_CHECK(n == count, "%s: needs %d comma-separated values, got %d (%s)", name, count,
                      static_cast<int>(n), help);
    for (int k = 0; k < count; ++k) {
      GISPH_INPUT_CHECK(std::isfinite(buf[k]), "%s: value %d is not a finite number (%s)", name, k + 1, help);
      values[k] = buf[k];
    }
  }
  std::string text;
  for (int k = 0; k < count; ++k) text += (k ? "," : "") + formatReal(values[k]);
  ctx.config->record(name, text);
  if (set) *set = given;
  PetscFunctionReturn(0);
}

PetscErrorCode readChoice(OptionContext ctx, const char *name, const char *help, const char *const *names,
                          int *choice) {
  PetscFunctionBeginUser;
  std::string value = names[*choice];
  std::string allowed;
  for (int k = 0; names[k]; ++k) allowed += std::string(k ? "|" : "") + names[k];
  const std::string full_help = std::string(help) + " (" + allowed + ")";
  PetscCall(readString(ctx, name, full_help.c_str(), &value));
  int found = -1;
  for (int k = 0; names[k]; ++k)
    if (value == names[k]) found = k;
  GISPH_INPUT_CHECK(found >= 0, "%s %s: unknown value; allowed: %s", name, value.c_str(), allowed.c_str());
  *choice = found;
  PetscFunctionReturn(0);
}

namespace {
const char *const kernel_names[] = {"wendland_c2", "cubic_spline", nullptr};
const char *const motion_names[] = {"isph", "none", "rotation", "uniform", nullptr};
const char *const rheology_names[] = {"newtonian", "bingham", "mc_bingham", "mu_i", nullptr};

PetscErrorCode readDiscretisation(MPI_Comm comm, Config *c) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, nullptr, "granular_isph: discretisation", nullptr);
  OptionContext ctx{PetscOptionsObject, c};
  PetscInt dim = c->dim;
  PetscCall(readInt(ctx, "-dim", "spatial dimension (2 or 3)", &dim));
  GISPH_INPUT_CHECK(dim == 2 || dim == 3, "-dim %d: must be 2 or 3", static_cast<int>(dim));
  c->dim = static_cast<int>(dim);
  PetscCall(readReal(ctx, "-dx", "initial particle spacing [m]", &c->dx));
  GISPH_INPUT_CHECK(c->dx > 0, "-dx %g: must be > 0 (initial particle spacing [m])", c->dx);
  int kernel = static_cast<int>(c->kernel);
  PetscCall(readChoice(ctx, "-kernel", "smoothing kernel", kernel_names, &kernel));
  c->kernel = static_cast<KernelType>(kernel);
  PetscCall(readReal(ctx, "-h_over_dx", "smoothing length h over particle spacing dx [-]", &c->h_over_dx));
  GISPH_INPUT_CHECK(c->h_over_dx >= 0.8 && c->h_over_dx <= 4.0, "-h_over_dx %g: must be in [0.8, 4]",
                    c->h_over_dx);
  PetscCall(readReal(ctx, "-kernel_support",
                     "kernel support radius over h [-] (the kernel is rescaled to it)", &c->support_over_h));
  GISPH_INPUT_CHECK(c->support_over_h >= 1.0 && c->support_over_h <= 4.0,
                    "-kernel_support %g: must be in [1, 4]", c->support_over_h);
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}

PetscErrorCode readTime(MPI_Comm comm, Config *c) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, nullptr, "granular_isph: time stepping", nullptr);
  OptionContext ctx{PetscOptionsObject, c};
  PetscCall(readReal(ctx, "-t_end", "end time [s]", &c->t_end));
  GISPH_INPUT_CHECK(c->t_end >= 0, "-t_end %g: must be >= 0 [s]", c->t_end);
  PetscCall(readReal(ctx, "-dt", "time step [s] (the maximum when -cfl > 0)", &c->dt));
  GISPH_INPUT_CHECK(c->dt > 0, "-dt %g: must be > 0 [s]", c->dt);
  PetscCall(readReal(
      ctx, "-cfl",
      "CFL number on velocity, dt = min(-dt, cfl h / max speed, sqrt(dx / |g|)); 0 = fixed dt [-]", &c->cfl));
  GISPH_INPUT_CHECK(c->cfl >= 0 && c->cfl <= 1, "-cfl %g: must be in [0, 1]", c->cfl);
  PetscCall(
      readInt(ctx, "-dt_retries",
              "a step whose viscous or pressure solve fails is redone from its start with half the dt, "
              "up to this many times (dt/2, dt/4, ...); the next step takes the normal dt again; 0 = stop "
              "at the first failure [-]",
              &c->dt_retries));
  GISPH_INPUT_CHECK(c->dt_retries >= 0 && c->dt_retries <= 10, "-dt_retries %d: must be in [0, 10]",
                    static_cast<int>(c->dt_retries));
  PetscCall(readInt(ctx, "-max_steps", "stop after this step number; -1 = no limit [-]", &c->max_steps));
  GISPH_INPUT_CHECK(c->max_steps >= -1, "-max_steps %d: must be >= -1", static_cast<int>(c->max_steps));
  PetscCall(
      readReal(ctx, "-wall_time_limit",
               "wall-clock budget of this run, for batch jobs with a time limit: the run ends at the last "
               "step that leaves room for two more and the final writes, with fields and checkpoint.h5 "
               "written (continue with -restart); 0 = none [s]",
               &c->wall_time_limit));
  GISPH_INPUT_CHECK(c->wall_time_limit >= 0, "-wall_time_limit %g: must be >= 0 [s]", c->wall_time_limit);
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}

PetscErrorCode readMaterial(MPI_Comm comm, Config *c) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, nullptr, "granular_isph: material", nullptr);
  OptionContext ctx{PetscOptionsObject, c};
  c->gravity = {0, 0, 0};
  c->gravity[c->dim - 1] = -9.81;
  PetscCall(readRealVector(ctx, "-gravity", "body force per unit mass gx,gy[,gz] [m/s2]", c->dim,
                           c->gravity.data(), nullptr));
  PetscCall(readReal(ctx, "-rho", "reference density [kg/m3]", &c->rho));
  GISPH_INPUT_CHECK(c->rho > 0, "-rho %g: must be > 0 [kg/m3]", c->rho);
  int rheology = static_cast<int>(c->rheology);
  PetscCall(readChoice(ctx, "-rheology",
                       "constitutive model: newtonian (constant -nu), bingham (nu0 + tau_y / gdot), "
                       "mc_bingham (tau_y = c + p tan phi), mu_i (Jop et al. 2006, with cohesion)",
                       rheology_names, &rheology));
  c->rheology = static_cast<Rheology>(rheology);
  PetscCall(rheologyOptionsFromOptions(ctx));
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}

PetscErrorCode readMotion(MPI_Comm comm, Config *c) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, nullptr, "granular_isph: prescribed kinematics (tests the particle machinery)",
                    nullptr);
  OptionContext ctx{PetscOptionsObject, c};
  int motion = static_cast<int>(c->motion);
  PetscCall(
      readChoice(ctx, "-motion", "prescribed velocity field of the fluid particles", motion_names, &motion));
  c->motion = static_cast<Motion>(motion);
  if (c->motion == Motion::Rotation || c->help) {
    PetscCall(readRealVector(ctx, "-motion_center", "centre of the rigid rotation x,y[,z] [m]", c->dim,
                             c->motion_center.data(), nullptr));
    PetscCall(readReal(ctx, "-motion_omega", "angular velocity about the z axis [rad/s]", &c->motion_omega));
  }
  if (c->motion == Motion::Uniform || c->help) {
    PetscCall(readRealVector(ctx, "-motion_velocity", "uniform velocity vx,vy[,vz] [m/s]", c->dim,
                             c->motion_velocity.data(), nullptr));
  }
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}

PetscErrorCode readOutput(MPI_Comm comm, Config *c) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, nullptr, "granular_isph: output, restart and logging", nullptr);
  OptionContext ctx{PetscOptionsObject, c};
  PetscCall(readString(ctx, "-output_dir", "directory of fields.h5, fields.xmf, steps.csv, checkpoint.h5",
                       &c->output_dir));
  GISPH_INPUT_CHECK(!c->output_dir.empty(), "-output_dir: must not be empty");
  PetscCall(readReal(ctx, "-output_interval", "simulated time between field outputs [s]; 0 = every step",
                     &c->output_interval));
  GISPH_INPUT_CHECK(c->output_interval >= 0, "-output_interval %g: must be >= 0 [s]", c->output_interval);
  PetscCall(
      readBool(ctx, "-output_wall_force",
               "write wall_force, the viscous force of the fluid on each wall particle, its mean since the "
               "previous output [N; N/m in 2D]",
               &c->output_wall_force));
  PetscCall(readReal(ctx, "-checkpoint_interval",
                     "simulated time between checkpoints [s]; 0 = only at the end (checkpoint.h5)",
                     &c->checkpoint_interval));
  GISPH_INPUT_CHECK(c->checkpoint_interval >= 0, "-checkpoint_interval %g: must be >= 0 [s]",
                    c->checkpoint_interval);
  PetscCall(readString(ctx, "-restart", "checkpoint file to continue from", &c->restart_file));
  if (!c->restart_file.empty()) {
    FILE *f = std::fopen(c->restart_file.c_str(), "rb");
    GISPH_INPUT_CHECK(f != nullptr, "-restart %s: file cannot be opened for reading",
                      c->restart_file.c_str());
    std::fclose(f);
  }
  PetscCall(readInt(ctx, "-log_interval", "steps between progress lines [-]", &c->log_interval));
  GISPH_INPUT_CHECK(c->log_interval >= 1, "-log_interval %d: must be >= 1",
                    static_cast<int>(c->log_interval));
  PetscCall(readBool(ctx, "-check_unused_options", "stop when an option was given that nobody reads",
                     &c->check_unused_options));
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode configFromOptions(MPI_Comm comm, Config *config) {
  PetscFunctionBeginUser;
  PetscBool help = PETSC_FALSE;
  PetscCall(PetscOptionsHasName(nullptr, nullptr, "-help", &help));
  config->help = help;
  PetscCall(readDiscretisation(comm, config));
  PetscCall(readTime(comm, config));
  PetscCall(readMaterial(comm, config));
  PetscCall(readMotion(comm, config));
  if (config->motion == Motion::Isph || config->help) PetscCall(solverOptionsFromOptions(comm, config));
  PetscCall(sceneOptionsFromOptions(comm, config));
  PetscCall(readOutput(comm, config));
  PetscFunctionReturn(0);
}

namespace {
std::size_t editDistance(const std::string &a, const std::string &b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}
} // namespace

namespace {
// A solver option of the inner solvers that composite preconditioners create at their set-up (block
// Jacobi and ASM: sub_; multigrid: mg_levels_, mg_coarse_; fieldsplit_, redundant_, telescope_; PCKSP:
// ksp_): PETSc reads it only in the first solve.
bool readAtPreconditionerSetUp(const std::string &name) {
  if (name.rfind("visc_", 0) != 0 && name.rfind("ppe_", 0) != 0) return false;
  for (const char *inner :
       {"_sub_", "_mg_", "_fieldsplit_", "_redundant_", "_telescope_", "_ksp_ksp_", "_ksp_pc_"})
    if (name.find(inner) != std::string::npos) return true;
  return false;
}
} // namespace

PetscErrorCode checkUnusedOptions(const Config &config, SolverOptions solver_options) {
  PetscFunctionBeginUser;
  if (!config.check_unused_options) PetscFunctionReturn(0);
  PetscInt n = 0;
  char **names = nullptr, **values = nullptr;
  PetscCall(PetscOptionsLeftGet(nullptr, &n, &names, &values));
  std::string first, first_value;
  for (PetscInt k = 0; k < n && first.empty(); ++k) {
    const std::string name = names[k];
    if (solver_options == SolverOptions::Deferred && readAtPreconditionerSetUp(name)) continue;
    first = "-" + name;
    first_value = values[k] ? values[k] : "";
  }
  PetscCall(PetscOptionsLeftRestore(nullptr, &n, &names, &values));
  if (first.empty()) PetscFunctionReturn(0);
  std::string hint;
  std::size_t best = 4;
  for (const auto &e : config.effective) {
    const std::size_t d = editDistance(first, e.first);
    if (d < best) {
      best = d;
      hint = "; did you mean " + e.first + "?";
    }
  }
  SETERRQ(PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
          "%s %s: no part of granular_isph reads this option (misspelt, or not used by this scene)%s; "
          "see -help for the options of this scene",
          first.c_str(), first_value.c_str(), hint.c_str());
}

} // namespace granular_isph
