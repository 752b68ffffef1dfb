// Options of the ISPH step: viscous scheme, walls, pressure Poisson equation, free surface, shifting.
#include "granular_isph/config.hpp"
#include "granular_isph/errors.hpp"

#include <string>

namespace granular_isph {

namespace {
const char *const scheme_names[] = {"implicit", "explicit", nullptr};
const char *const slip_names[] = {"no_slip", "free_slip", nullptr};
const char *const surface_names[] = {"density", "div_r", "none", nullptr};
const char *const laplacian_names[] = {"consistent", "morris", nullptr};
const char *const wall_pressure_names[] = {"hydrostatic", "tangent_extrapolated", nullptr};
const char *const block_pc_names[] = {"ssor", "jacobi", nullptr};
const char *const visc_guess_names[] = {"last_increment", "velocity", nullptr};
const char *const pc_matrix_names[] = {"full", "nearest", nullptr};

// -<system>_pc_matrix and its threshold: what the preconditioner of that system is built from.
PetscErrorCode readPcMatrix(OptionContext ctx, const std::string &system, PcMatrix *kind, double *threshold) {
  PetscFunctionBeginUser;
  int choice = static_cast<int>(*kind);
  const std::string name = "-" + system + "_pc_matrix", tname = name + "_threshold";
  PetscCall(readChoice(ctx, name.c_str(),
                       "matrix the preconditioner is built from: full (the system matrix) or nearest (its "
                       "largest off-diagonals, the rest lumped onto the diagonal; the Krylov operator stays "
                       "the full matrix)",
                       pc_matrix_names, &choice));
  *kind = static_cast<PcMatrix>(choice);
  if (*kind == PcMatrix::Nearest || ctx.config->help) {
    PetscCall(readReal(ctx, tname.c_str(),
                       "nearest: keep a_ij when |a_ij| >= this times the smaller of the largest off-diagonal "
                       "magnitudes of rows i and j [-]",
                       threshold));
    GISPH_INPUT_CHECK(*threshold > 0 && *threshold <= 1, "%s %g: must be in (0, 1]", tname.c_str(),
                      *threshold);
  }
  PetscFunctionReturn(0);
}

// -<system>_pc_reuse and its growth rule: how many steps one preconditioner serves.
PetscErrorCode readPcReuse(OptionContext ctx, const std::string &system, PetscInt *steps, double *growth) {
  PetscFunctionBeginUser;
  const std::string name = "-" + system + "_pc_reuse", gname = name + "_growth";
  PetscCall(
      readInt(ctx, name.c_str(),
              "steps one preconditioner serves: it is built for the operator of one step and applied to "
              "the next ones with their rows permuted to its own; 1 = rebuilt every step [-]",
              steps));
  GISPH_INPUT_CHECK(*steps >= 1, "%s %d: must be >= 1", name.c_str(), static_cast<int>(*steps));
  if (*steps > 1 || ctx.config->help) {
    PetscCall(readReal(ctx, gname.c_str(),
                       "reuse: rebuilt earlier when a solve needs more than this times the iterations it "
                       "needed with the fresh preconditioner [-]",
                       growth));
    GISPH_INPUT_CHECK(*growth >= 1, "%s %g: must be >= 1", gname.c_str(), *growth);
  }
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode solverOptionsFromOptions(MPI_Comm comm, Config *c) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, nullptr,
                    "granular_isph: ISPH step (solvers: -visc_ksp_*, -visc_pc_*, -ppe_ksp_*, -ppe_pc_*)",
                    nullptr);
  OptionContext ctx{PetscOptionsObject, c};
  int scheme = static_cast<int>(c->viscosity_scheme);
  PetscCall(readChoice(ctx, "-viscosity_scheme",
                       "viscous term: implicit (eq. 8), or explicit (only to measure what implicit buys)",
                       scheme_names, &scheme));
  c->viscosity_scheme = static_cast<ViscosityScheme>(scheme);
  if (c->viscosity_scheme == ViscosityScheme::Explicit || c->help) {
    PetscCall(
        readReal(ctx, "-explicit_growth_limit",
                 "explicit mode stops when the maximum speed grows by more than this factor in one step [-]",
                 &c->explicit_growth_limit));
    GISPH_INPUT_CHECK(c->explicit_growth_limit > 1, "-explicit_growth_limit %g: must be > 1",
                      c->explicit_growth_limit);
  }
  PetscCall(
      readReal(ctx, "-speed_limit",
               "the run stops as diverged when a particle is faster than this; < 0: 10 sqrt(2 |g| L) + 10 "
               "with L the domain diagonal [m/s]",
               &c->speed_limit));
  int slip = static_cast<int>(c->wall_slip);
  PetscCall(readChoice(ctx, "-wall_slip", "tangential wall condition", slip_names, &slip));
  c->wall_slip = static_cast<WallSlip>(slip);
  if (c->wall_slip == WallSlip::NoSlip || c->help) {
    PetscCall(
        readReal(ctx, "-wall_beta_max",
                 "cap of the no-slip extrapolation factor beta = 1 + d_wall/d_fluid (Morris et al. 1997) [-]",
                 &c->wall_beta_max));
    GISPH_INPUT_CHECK(c->wall_beta_max >= 1, "-wall_beta_max %g: must be >= 1", c->wall_beta_max);
  }
  PetscCall(
      readReal(ctx, "-ppe_density_relaxation",
               "alpha of the PPE source rho0 div(v*)/dt + alpha (rho0 - rho)/dt^2 (Asai et al. 2012), the "
               "second term where no free-surface particle is within the support [-]",
               &c->ppe_density_relaxation));
  GISPH_INPUT_CHECK(c->ppe_density_relaxation >= 0 && c->ppe_density_relaxation <= 1,
                    "-ppe_density_relaxation %g: must be in [0, 1]", c->ppe_density_relaxation);
  PetscCall(readReal(ctx, "-ppe_mean_pressure",
                     "mean pressure of a closed domain (no free-surface particle), where incompressibility "
                     "leaves the level free: the load of a lid that confines the material [Pa]",
                     &c->ppe_mean_pressure));
  int laplacian = static_cast<int>(c->ppe_laplacian);
  PetscCall(readChoice(ctx, "-ppe_laplacian",
                       "PPE Laplacian: consistent (Morris with its first-order error removed) or morris",
                       laplacian_names, &laplacian));
  c->ppe_laplacian = static_cast<PpeLaplacian>(laplacian);
  int wall_pressure = static_cast<int>(c->wall_pressure);
  PetscCall(readChoice(ctx, "-wall_pressure",
                       "pressure of a wall particle in a fluid particle's sums: hydrostatic (p_i + rho0 g . "
                       "(x_w - x_i)) or tangent_extrapolated (the normal part of that, the tangential part "
                       "from the particle's own pressure gradient; docs/theory.md 9.2)",
                       wall_pressure_names, &wall_pressure));
  c->wall_pressure = static_cast<WallPressure>(wall_pressure);
  PetscCall(
      readReal(ctx, "-correction_min_conditioning",
               "experimental: the kernel-gradient correction is applied where the smallest over the largest "
               "eigenvalue of a particle's moment matrix is at least this, else the plain kernel gradient; "
               "0 = wherever the matrix is invertible (docs/theory.md 3) [-]",
               &c->correction_min_conditioning));
  GISPH_INPUT_CHECK(c->correction_min_conditioning >= 0 && c->correction_min_conditioning < 1,
                    "-correction_min_conditioning %g: must be in [0, 1)", c->correction_min_conditioning);
  PetscCall(readPcMatrix(ctx, "visc", &c->visc_pc_matrix, &c->visc_pc_matrix_threshold));
  PetscCall(readPcMatrix(ctx, "ppe", &c->ppe_pc_matrix, &c->ppe_pc_matrix_threshold));
  PetscCall(readPcReuse(ctx, "visc", &c->visc_pc_reuse, &c->visc_pc_reuse_growth));
  PetscCall(readPcReuse(ctx, "ppe", &c->ppe_pc_reuse, &c->ppe_pc_reuse_growth));
  PetscCall(readReal(
      ctx, "-visc_jacobi_margin",
      "the viscous system uses Jacobi instead of BoomerAMG when every row is diagonally dominant by "
      "at least this margin, min (a_ii - sum|a_ij|)/a_ii (small nu dt/dx^2), and then solves the "
      "velocity components together (block CG, -visc_block_pc); 0 = never; a given -visc_pc_type wins [-]",
      &c->visc_jacobi_margin));
  GISPH_INPUT_CHECK(c->visc_jacobi_margin >= 0 && c->visc_jacobi_margin <= 1,
                    "-visc_jacobi_margin %g: must be in [0, 1]", c->visc_jacobi_margin);
  PetscCall(readReal(
      ctx, "-visc_matrix_free_margin",
      "a constant-viscosity scene solves its viscous system by Jacobi sweeps over the particle pairs, "
      "without a matrix, while its rows are diagonally dominant by at least this margin (water at an "
      "advective dt: 0.9999; measured in the sweeps' own pass, from the first step; below it the matrix "
      "for the rest of the run); 0 = never; a given -visc_ksp_type or -visc_pc_type keeps the matrix [-]",
      &c->visc_matrix_free_margin));
  GISPH_INPUT_CHECK(c->visc_matrix_free_margin >= 0 && c->visc_matrix_free_margin < 1,
                    "-visc_matrix_free_margin %g: must be in [0, 1)", c->visc_matrix_free_margin);
  int guess = static_cast<int>(c->visc_guess);
  PetscCall(
      readChoice(ctx, "-visc_guess",
                 "initial guess of the viscous solve: last_increment (v^n plus the particle's predictor "
                 "increment v* - v^n of its last step, scaled by the dt ratio) or velocity (v^n)",
                 visc_guess_names, &guess));
  c->visc_guess = static_cast<ViscGuess>(guess);
  int block_pc = c->visc_block_ssor ? 0 : 1;
  PetscCall(
      readChoice(ctx, "-visc_block_pc",
                 "preconditioner of the block CG that solves the velocity components together under "
                 "-visc_jacobi_margin: ssor (symmetric Gauss-Seidel over all rows, the ranks swept in colour "
                 "order, by Eisenstat's trick) or jacobi",
                 block_pc_names, &block_pc));
  c->visc_block_ssor = block_pc == 0;
  if (c->visc_block_ssor || c->help) {
    PetscCall(
        readReal(ctx, "-visc_block_ssor_omega",
                 "SSOR relaxation factor of the block solve, in (0, 2); 0 = 1 + 0.6 (1 - sqrt(margin)) from "
                 "the matrix's dominance margin (docs/theory.md 9.1) [-]",
                 &c->visc_block_ssor_omega));
    GISPH_INPUT_CHECK(
        c->visc_block_ssor_omega == 0 || (c->visc_block_ssor_omega > 0 && c->visc_block_ssor_omega < 2),
        "-visc_block_ssor_omega %g: must be 0 (from the margin) or in (0, 2)", c->visc_block_ssor_omega);
  }
  int method = static_cast<int>(c->free_surface_method);
  PetscCall(readChoice(
      ctx, "-free_surface_method",
      "free-surface detection: density (rho/rho0 below the threshold), div_r (div r below it), none",
      surface_names, &method));
  c->free_surface_method = static_cast<FreeSurfaceMethod>(method);
  if (c->free_surface_method != FreeSurfaceMethod::None || c->help) {
    c->free_surface_threshold =
        c->free_surface_method == FreeSurfaceMethod::DivR ? (c->dim == 2 ? 1.5 : 2.4) : 0.9;
    PetscCall(readReal(
        ctx, "-free_surface_threshold",
        "a particle below it is on the free surface: rho/rho0 (default 0.9) or div r (1.5 in 2D, 2.4 "
        "in 3D) [-]",
        &c->free_surface_threshold));
    GISPH_INPUT_CHECK(c->free_surface_threshold > 0, "-free_surface_threshold %g: must be > 0",
                      c->free_surface_threshold);
    PetscCall(
        readReal(ctx, "-free_surface_hysteresis",
                 "a particle flagged in the last step stays on the free surface below threshold (1 + this): "
                 "a particle at the threshold would flip every step [-]",
                 &c->free_surface_hysteresis));
    GISPH_INPUT_CHECK(
        c->free_surface_hysteresis >= 0 && c->free_surface_hysteresis <= 0.05,
        "-free_surface_hysteresis %g: must be in [0, 0.05] (the second layer of a lattice has 0.98 "
        "rho0)",
        c->free_surface_hysteresis);
    PetscCall(
        readReal(ctx, "-free_surface_link_distance",
                 "fluid pairs closer than this anchor a group of particles to a free-surface particle; a "
                 "group linked to none through such pairs is on the free surface (0: every pair of the "
                 "support) [dx]",
                 &c->free_surface_link_distance));
    const double support_in_dx = c->support() / c->dx;
    GISPH_INPUT_CHECK(c->free_surface_link_distance >= 0 && c->free_surface_link_distance <= support_in_dx,
                      "-free_surface_link_distance %g: must be in [0, %g] (0 = every pair of the support)",
                      c->free_surface_link_distance, support_in_dx);
  }
  PetscCall(readReal(
      ctx, "-shifting_coefficient",
      "A of the shifting diffusion D = A h |v| dt (Lind et al. 2012; Skillen et al. 2013); 0 = off [-]",
      &c->shifting_coefficient));
  GISPH_INPUT_CHECK(c->shifting_coefficient >= 0, "-shifting_coefficient %g: must be >= 0",
                    c->shifting_coefficient);
  if (c->shifting_coefficient > 0 || c->help) {
    PetscCall(
        readReal(ctx, "-shifting_max", "largest shift per step, in particle spacings [-]", &c->shifting_max));
    GISPH_INPUT_CHECK(c->shifting_max > 0 && c->shifting_max <= 0.5, "-shifting_max %g: must be in (0, 0.5]",
                      c->shifting_max);
  }
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}

} // namespace granular_isph
