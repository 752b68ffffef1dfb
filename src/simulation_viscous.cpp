// The viscous predictor of the step with the viscosity the rheology gives: lagged from step n
// (-visc_picard_max_it 1, the seed's choice) or iterated within the step by Picard,
//   nu_k = nu(gdot(v*_{k-1}), p^n),  solve eq. (8) with nu_k for v*_k,  v*_0's viscosity from v^n,
// until the nonlinear residual |b(nu_k) - A(nu_k) v*_{k-1}| / |b(nu_k)| <= rtol (v*_{k-1} then solves
// the system with its own viscosity; k counts the solves). The iterations keep the pair list, the matrix
// structure and the KSP; only values change. A constant-viscosity Newtonian scene skips all of it.
#include "granular_isph/logging.hpp"
#include "granular_isph/shear_rate.hpp"
#include "granular_isph/simulation.hpp"

#include <algorithm>

namespace granular_isph {

PetscErrorCode Simulation::updateViscosity(const IsphContext &ctx, const double *velocity) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(rheology_event_, 0, 0, 0, 0));
  std::vector<double> gdot;
  shearRates(ctx, velocity, &gdot);
  double *nu = store_.real(fields_.viscosity), *shear = store_.real(fields_.shear_rate);
  const double *p = store_.real(fields_.pressure);
  for (std::size_t i = 0; i < store_.numLocal(); ++i) nu[i] = 0.0;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    shear[i] = gdot[k];
    nu[i] = rheology_->viscosity(gdot[k], p[i]);
  }
  PetscCall(PetscLogEventEnd(rheology_event_, 0, 0, 0, 0));
  PetscCall(halo_.gatherReal(&store_, fields_.viscosity));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::viscousPredict(IsphContext *ctx, double dt, PetscInt nlocal) {
  PetscFunctionBeginUser;
  double *vs = store_.real(fields_.velocity_star);
  const double *v = store_.real(fields_.velocity);
  for (std::size_t i : ctx->fluid)
    for (int d = 0; d < 3; ++d) vs[3 * i + d] = v[3 * i + d];
  // the guess v^n + dt a, a = (v* - v^n) / dt of the particle's last step: the part of the increment
  // that persists from step to step (gravity against the pressure gradient, the viscous term of a
  // steady shear) is then guessed, not solved for. velocity_star stays v^n: the wall terms lag it.
  ctx->viscous_rate = visc_rate_ >= 0 ? store_.real(visc_rate_) : nullptr;
  picard_report_ = PicardReport{};
  if (!rheology_->needsShearRate()) {
    double *nu = store_.real(fields_.viscosity);
    for (std::size_t i : ctx->fluid) nu[i] = config_.nu; // for the output only
    PetscCall(PetscLogEventBegin(stepEvents().visc_predict, 0, 0, 0, 0));
    PetscCall(visc_.predict(*ctx, dt, nlocal, false, -1.0, &visc_report_));
    PetscCall(PetscLogEventEnd(stepEvents().visc_predict, 0, 0, 0, 0));
    PetscCall(recordViscousRate(*ctx, dt));
    PetscCall(recordWallForces(*ctx, dt));
    PetscFunctionReturn(0);
  }
  ctx->viscosity = store_.real(fields_.viscosity);
  const PetscInt max_it =
      config_.viscosity_scheme == ViscosityScheme::Explicit ? 1 : config_.rheo.picard_max_it;
  ViscousReport total;
  for (PetscInt k = 0; k < max_it; ++k) {
    if (k > 0) PetscCall(halo_.gatherReal(&store_, fields_.velocity_star));
    PetscCall(updateViscosity(*ctx, k == 0 ? v : vs));
    ViscousReport r;
    // from the second iteration on, the initial residual of the solve is the nonlinear residual of
    // the last iterate: when it is small enough, that iterate is the answer and nothing is solved
    PetscCall(PetscLogEventBegin(stepEvents().visc_predict, 0, 0, 0, 0));
    PetscCall(visc_.predict(*ctx, dt, nlocal, k > 0, k > 0 ? config_.rheo.picard_rtol : -1.0, &r));
    PetscCall(PetscLogEventEnd(stepEvents().visc_predict, 0, 0, 0, 0));
    total.iterations += r.iterations;
    total.residual = std::max(total.residual, r.residual);
    if (k > 0) {
      picard_report_.residual = r.initial_residual;
      if (r.guess_accepted) {
        picard_report_.converged = true;
        break;
      }
    }
    picard_report_.iterations = static_cast<int>(k + 1);
  }
  visc_report_ = total;
  PetscCall(recordViscousRate(*ctx, dt));
  PetscCall(recordWallForces(*ctx, dt));
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::recordViscousRate(const IsphContext &ctx, double dt) {
  PetscFunctionBeginUser;
  if (visc_rate_ < 0) PetscFunctionReturn(0);
  double *rate = store_.real(visc_rate_);
  const double *vs = store_.real(fields_.velocity_star), *v = store_.real(fields_.velocity);
  for (std::size_t i : ctx.fluid)
    for (int d = 0; d < 3; ++d) rate[3 * i + d] = (vs[3 * i + d] - v[3 * i + d]) / dt;
  PetscFunctionReturn(0);
}

PetscErrorCode Simulation::recordWallForces(const IsphContext &ctx, double dt) {
  PetscFunctionBeginUser;
  if (wall_force_ < 0) PetscFunctionReturn(0);
  PetscCall(PetscLogEventBegin(stepEvents().wall_forces, 0, 0, 0, 0));
  double *force = store_.real(wall_force_step_);
  std::fill(force, force + 3 * store_.numLocal(), 0.0);
  visc_.wallForces(ctx, force);
  PetscCall(halo_.scatterAddReal(&store_, wall_force_step_));
  // a retried step restores the field with the others, so only the step that passed adds its impulse
  double *impulse = store_.real(wall_force_);
  for (std::size_t k = 0; k < 3 * store_.numOwned(); ++k) impulse[k] += dt * force[k];
  PetscCall(PetscLogEventEnd(stepEvents().wall_forces, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

} // namespace granular_isph
