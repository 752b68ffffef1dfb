#include "granular_isph/logging.hpp"

#include <cmath>
#include <cstdio>

namespace granular_isph {

const LogStages &logStages() {
  static LogStages stages = [] {
    LogStages s;
    PetscLogStageRegister("Set-up", &s.setup);
    PetscLogStageRegister("Migrate", &s.migrate);
    PetscLogStageRegister("Halo", &s.halo);
    PetscLogStageRegister("Neighbours", &s.neighbours);
    PetscLogStageRegister("State", &s.state);
    PetscLogStageRegister("Motion", &s.motion);
    PetscLogStageRegister("Output", &s.output);
    return s;
  }();
  return stages;
}

const StepEvents &stepEvents() {
  static StepEvents e = [] {
    StepEvents v;
    PetscClassId id;
    PetscClassIdRegister("granular_isph step", &id);
    PetscLogEventRegister("StepContext", id, &v.context);
    PetscLogEventRegister("ViscRows", id, &v.visc_rows);
    PetscLogEventRegister("ViscJacobi", id, &v.visc_jacobi);
    PetscLogEventRegister("PpeRows", id, &v.ppe_rows);
    PetscLogEventRegister("CorrectVelocity", id, &v.correct);
    PetscLogEventRegister("WallContact", id, &v.contact);
    PetscLogEventRegister("WallPressure", id, &v.wall_pressure);
    PetscLogEventRegister("Shifting", id, &v.shifting);
    PetscLogEventRegister("ViscPredict", id, &v.visc_predict);
    PetscLogEventRegister("ViscComponents", id, &v.visc_components);
    PetscLogEventRegister("PressureSolve", id, &v.pressure_solve);
    PetscLogEventRegister("ViscWallForces", id, &v.wall_forces);
    return v;
  }();
  return e;
}

std::string formatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

std::string formatProgress(const ProgressLine &p) {
  const double remaining_steps = p.dt > 0 ? std::max(0.0, (p.t_end - p.time) / p.dt) : 0.0;
  char buf[384];
  const int n = std::snprintf(
      buf, sizeof buf,
      "step %7lld  t %.4e s  dt %.3e s  N %lld  imbalance %.3f  %.3e s/step  max|v| %.3e m/s  ETA %s",
      static_cast<long long>(p.step), p.time, p.dt, static_cast<long long>(p.particles), p.imbalance,
      p.seconds_per_step, p.max_speed, formatDuration(remaining_steps * p.seconds_per_step).c_str());
  int m = n;
  // one Picard solve is the lagged viscosity: no nonlinear residual is measured
  if (p.picard_its == 1 && m > 0 && m < static_cast<int>(sizeof buf))
    m += std::snprintf(buf + m, sizeof buf - m, "  picard lagged");
  else if (p.picard_its > 1 && m > 0 && m < static_cast<int>(sizeof buf))
    m += std::snprintf(buf + m, sizeof buf - m, "  picard %d its res %.1e", p.picard_its, p.picard_residual);
  if (p.visc_its >= 0 && m > 0 && m < static_cast<int>(sizeof buf))
    std::snprintf(buf + m, sizeof buf - m, "  visc %ld its res %.1e  ppe %ld its res %.1e", p.visc_its,
                  p.visc_residual, p.ppe_its, p.ppe_residual);
  return buf;
}

} // namespace granular_isph
