#include "granular_isph/pressure_solver.hpp"

#include "granular_isph/logging.hpp"
#include "granular_isph/operators.hpp"

#include <algorithm>
#include <cmath>

namespace granular_isph {

PressureSolver::~PressureSolver() {
  if (A_) MatDestroy(&A_);
}

PetscErrorCode PressureSolver::setUp(MPI_Comm comm, PpeLaplacian laplacian) {
  PetscFunctionBeginUser;
  comm_ = comm;
  // the consistent Laplacian is not symmetric near a free surface: GMRES; the Morris one is: CG
  PetscCall(
      solver_.setUp(comm, "ppe_", laplacian == PpeLaplacian::Consistent ? KSPGMRES : KSPCG, kPressureRtol));
  PetscCall(PetscOptionsHasName(nullptr, "ppe_", "-ksp_type", &user_ksp_type_));
  PetscFunctionReturn(0);
}

namespace {
double dot3(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// p_w - p_i of fluid particle i and wall particle w, x_iw = x_i - x_w (docs/theory.md 9.2)
double wallPressureDifference(const IsphContext &ctx, std::size_t i, std::size_t w, const double *x_iw) {
  const Config &c = *ctx.config;
  if (ctx.wall_tangent_gradient.empty()) return -c.rho * dot3(c.gravity.data(), x_iw);
  const double *n = ctx.store->real(ctx.f->wall_normal) + 3 * w;
  const double *G = &ctx.wall_tangent_gradient[3 * i];
  const double n_x = dot3(n, x_iw);
  return -c.rho * dot3(c.gravity.data(), n) * n_x - (dot3(G, x_iw) - dot3(G, n) * n_x);
}

} // namespace

void assemblePressureRows(const IsphContext &ctx, double dt, bool consistent, RowBuffer *rows,
                          std::vector<double> *rhs) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *vs = s.real(ctx.f->velocity_star), *rho = s.real(ctx.f->density);
  const double *surface = s.real(ctx.f->free_surface), *pressure = s.real(ctx.f->pressure);
  const std::int64_t *row = s.integer(ctx.f->fluid_row);
  const double V = ctx.volume, rho0 = c.rho, alpha = c.ppe_density_relaxation;
  rows->clear();
  rows->reserve(ctx.fluid.size(), p.j.size());
  const PetscInt first = ctx.fluid.empty() ? 0 : static_cast<PetscInt>(row[ctx.fluid[0]]);
  rows->setColumnRange(first, first + static_cast<PetscInt>(ctx.fluid.size()));
  rhs->assign(ctx.fluid.size(), 0.0);
  // per pair of the current particle: x_ij, c_ij, L_i grad W_ij, the neighbour's kind and row, computed
  // once for both passes (the second then reads only these)
  enum class Neighbour : char { Interior, Surface, Wall };
  struct PairTerms {
    double g[3], cij, corrected; // c_ij (Morris) and c^_ij (x_ij is recomputed for the few wall pairs)
    PetscInt column;
    Neighbour kind;
  };
  std::vector<PairTerms> terms;
  // the arrays of the hot loop in locals: the stores of the row buffer would make the compiler reload
  // them through ctx for every pair
  const double *x = s.real(ctx.f->position), *F = p.f.data();
  const std::int64_t *kind = s.integer(ctx.f->kind);
  const int *neighbour = p.j.data();
  const double laplacian_scale = ctx.laplacian_scale, eta2 = ctx.eta2;
  const bool hydrostatic_walls = ctx.wall_tangent_gradient.empty();
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    double diag = 0.0, div = 0.0, surface_term = 0.0, wall_term = 0.0, b[3] = {0, 0, 0};
    const bool dirichlet = surface[i] > 0.5;
    bool full_support = true; // no free-surface particle within the support
    const std::int64_t begin = p.begin(i), end = p.end(i);
    const double *Li = ctx.L + 9 * i, *xi = &x[3 * i], *vi = &vs[3 * i];
    // pass 1: divergence of v*, and b_i = sum_j c_ij (x_j - x_i), the first-order error of the stencil
    terms.resize(static_cast<std::size_t>(end - begin));
    for (auto e = begin; e < end; ++e) {
      const auto j = static_cast<std::size_t>(neighbour[e]);
      const bool surface_j = surface[j] > 0.5;
      if (surface_j) full_support = false;
      PairTerms &t = terms[static_cast<std::size_t>(e - begin)];
      t.kind = kind[j] != kFluid ? Neighbour::Wall : (surface_j ? Neighbour::Surface : Neighbour::Interior);
      t.column = static_cast<PetscInt>(row[j]);
      // as ctx.pair and ctx.laplacianWeight
      double xij[3], r2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        xij[a] = xi[a] - x[3 * j + a];
        r2 += xij[a] * xij[a];
      }
      t.cij = -2.0 * laplacian_scale * V * F[e] * r2 / (r2 + eta2);
      correctedKernelGradient(Li, F[e], xij, t.g);
      double dv[3];
      for (int a = 0; a < 3; ++a) {
        dv[a] = vs[3 * j + a] - vi[a];
        b[a] -= t.cij * xij[a];
      }
      div += V * dot3(dv, t.g);
    }
    if (!consistent) b[0] = b[1] = b[2] = 0.0;
    // the weights c^_ij = c_ij - V b_i . (L_i grad W_ij), exact for linear p on any support
    double fluid_sum = 0.0, unknown_abs = 0.0;
    for (PairTerms &t : terms) {
      t.corrected = t.cij - V * dot3(b, t.g);
      if (t.kind == Neighbour::Wall) continue;
      fluid_sum += t.corrected;
      if (t.kind == Neighbour::Interior) unknown_abs += std::fabs(t.corrected);
    }
    // The correction can turn weights negative where the support is badly truncated. In a row that
    // then loses diagonal dominance (sum of the fluid weights below the sum of |weights| of the
    // unknowns) the matrix can be singular: two sprayed particles near the flume's end wall formed a
    // 2 x 2 block with a zero eigenvalue and GMRES broke down at every dt (docs/theory.md 9.2). Such a
    // row keeps the Morris weights, which are positive.
    const bool morris_row = consistent && !dirichlet && fluid_sum < unknown_abs;
    // pass 2: the row from the stored terms
    OrderedRow out(rows, terms.size(), static_cast<PetscInt>(row[i]));
    // the neighbour of term q, read only by the wall and surface pairs
    auto neighbourOf = [&](std::size_t q) { return neighbour[begin + static_cast<std::int64_t>(q)]; };
    for (std::size_t q = 0; q < terms.size(); ++q) {
      const PairTerms &t = terms[q];
      const double cij = morris_row ? t.cij : t.corrected;
      // wall pairs: p_w - p_i is known, by default rho0 g . (x_w - x_i) = -rho0 g . x_ij (written out
      // here so that the default's rounding stays that of the runs made before -wall_pressure)
      if (t.kind == Neighbour::Wall) {
        const int w = neighbourOf(q);
        double xij[3];
        ctx.pair(i, w, xij);
        if (hydrostatic_walls)
          wall_term -= cij * rho0 * dot3(c.gravity.data(), xij);
        else
          wall_term += cij * wallPressureDifference(ctx, i, static_cast<std::size_t>(w), xij);
        continue;
      }
      diag += cij;
      if (dirichlet) continue;
      if (t.kind == Neighbour::Interior)
        out.add(t.column, -V * cij);
      else
        surface_term += cij * pressure[neighbourOf(q)]; // known Dirichlet value
    }
    if (diag <= 0.0) diag = 1.0; // an isolated particle: p = 0
    out.close(V * diag);
    if (dirichlet) {
      (*rhs)[k] = V * diag * pressure[i];
      continue;
    }
    // The density-invariance term only where the support is full: next to the free surface the
    // summation density is low from the missing neighbours, not from expansion, and the term would
    // pull the interior towards the surface.
    const double relaxation = full_support ? alpha * (rho0 - rho[i]) / (dt * dt) : 0.0;
    const double source = rho0 * div / dt + relaxation;
    // sum_fluid c_ij (p_i - p_j) = -source + sum_surface c_ij p_j + sum_wall c_iw (p_w - p_i)
    (*rhs)[k] = V * (-source + surface_term + wall_term);
  }
}

PetscErrorCode PressureSolver::solve(const IsphContext &ctx, double dt, PetscInt nlocal,
                                     std::int64_t surface_total, SolveReport *report) {
  PetscFunctionBeginUser;
  std::vector<double> rhs;
  // Without a free surface every support is full (walls fill them) and the correction has nothing to
  // do; leaving it out keeps the singular pure-Neumann matrix symmetric, so removing the constant from
  // the right-hand side makes it consistent.
  const bool consistent = ctx.config->ppe_laplacian == PpeLaplacian::Consistent && surface_total > 0;
  // the last step's matrix goes first: the new rows then reuse its memory (the first step faulted in
  // a second matrix's worth, 190 MB at 400k particles, while the set-up's was still held)
  PetscCall(solver_.releaseOperator(&A_));
  PetscCall(PetscLogEventBegin(stepEvents().ppe_rows, 0, 0, 0, 0));
  assemblePressureRows(ctx, dt, consistent, &rows_, &rhs);
  PetscCall(PetscLogEventEnd(stepEvents().ppe_rows, 0, 0, 0, 0));
  const RowStats stats = rows_.stats(); // the matrix's norm, without reading it again
  PetscCall(assembleMatrix(comm_, &rows_, &A_));
  // Without a free surface the matrix is symmetric and singular: CG handles the consistent singular
  // system, while GMRES broke down there (Poiseuille, nu 1e-2, dt 1e-2); the user's -ppe_ksp_type wins.
  if (!user_ksp_type_ && ctx.config->ppe_laplacian == PpeLaplacian::Consistent)
    PetscCall(KSPSetType(solver_.ksp(), surface_total == 0 ? KSPCG : KSPGMRES));
  PetscCall(solver_.setOperator(A_, surface_total == 0, ctx.rows_before.empty() ? nullptr : &ctx.rows_before,
                                &stats));
  Vec b, x, reference;
  PetscCall(MatCreateVecs(A_, &x, &b));
  PetscCall(VecDuplicate(x, &reference));
  double *pressure = ctx.store->real(ctx.f->pressure);
  // size of the solution: the pressure itself, at least the hydrostatic pressure over one spacing, the
  // pressure that stops the particle's v^ within one spacing in one step (no gravity, a flow), and the
  // confining level
  const double rho = ctx.config->rho, dx = ctx.config->dx;
  // closed: the solve gives the mean-zero pressure and the level is the confining load
  const double level = surface_total == 0 ? ctx.config->ppe_mean_pressure : 0.0;
  const double p_floor = rho * ctx.config->gravityMagnitude() * dx + std::fabs(level);
  const double *v_hat = ctx.store->real(ctx.f->velocity_star);
  PetscScalar *bb, *xx, *rr;
  PetscCall(VecGetArray(b, &bb));
  PetscCall(VecGetArray(x, &xx));
  PetscCall(VecGetArray(reference, &rr));
  for (PetscInt k = 0; k < nlocal; ++k) {
    bb[k] = rhs[k];
    xx[k] = pressure[ctx.fluid[k]] - level; // warm start: p^n (surface rows: their Dirichlet value)
    const double *vk = &v_hat[3 * ctx.fluid[k]];
    const double speed = std::sqrt(vk[0] * vk[0] + vk[1] * vk[1] + vk[2] * vk[2]);
    rr[k] = std::fabs(pressure[ctx.fluid[k]] - level) + p_floor + rho * speed * dx / dt;
  }
  PetscCall(VecRestoreArray(b, &bb));
  PetscCall(VecRestoreArray(x, &xx));
  PetscCall(VecRestoreArray(reference, &rr));
  PetscCall(solver_.solve(b, x, reference, "ppe", ctx.step, report));
  PetscCall(VecDestroy(&reference));
  const PetscScalar *sol;
  PetscCall(VecGetArrayRead(x, &sol));
  for (PetscInt k = 0; k < nlocal; ++k) pressure[ctx.fluid[k]] = sol[k] + level;
  PetscCall(VecRestoreArrayRead(x, &sol));
  PetscCall(VecDestroy(&b));
  PetscCall(VecDestroy(&x));
  PetscFunctionReturn(0);
}

void setSurfacePressure(const IsphContext &ctx) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  ParticleStore &s = *ctx.store;
  const double *surface = s.real(ctx.f->free_surface);
  double *pressure = s.real(ctx.f->pressure), *surface_normal = s.real(ctx.f->surface_normal);
  for (std::size_t i : ctx.fluid) {
    if (surface[i] < 0.5) continue;
    // Colour gradients over all neighbours and over the fluid ones only. Where the surface meets a
    // wall that rises above it, the first leans away from the wall and the second towards it by about
    // the same angle: their bisector is the surface normal (exact for a level surface in a tank).
    double all[3] = {0, 0, 0}, fluid[3] = {0, 0, 0};
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      double xij[3];
      ctx.pair(i, p.j[e], xij);
      for (int a = 0; a < 3; ++a) {
        all[a] += p.f[e] * xij[a];
        if (ctx.isFluid(p.j[e])) fluid[a] += p.f[e] * xij[a];
      }
    }
    const double na = std::sqrt(dot3(all, all)), nf = std::sqrt(dot3(fluid, fluid));
    double gc[3];
    for (int a = 0; a < 3; ++a) gc[a] = (na > 0 ? all[a] / na : 0.0) + (nf > 0 ? fluid[a] / nf : 0.0);
    const double norm = std::sqrt(dot3(gc, gc));
    // outward normal n = -grad C / |grad C|; the particle centre lies dx/2 below the surface
    const double g_n = norm > 0 ? -dot3(c.gravity.data(), gc) / norm : 0.0;
    pressure[i] = std::max(0.0, -c.rho * g_n) * 0.5 * c.dx;
    for (int a = 0; a < 3; ++a) surface_normal[3 * i + a] = norm > 0 ? -gc[a] / norm : 0.0;
  }
}

namespace {
// The gradient of a pressure field at particle i, pair by pair: sum_j V dp_j L_i grad W_ij =
// V L_i sum_j dp_j F_ij x_ij, and L_i is the same for every pair, so it is applied once to the sum
// (3 products a pair instead of 12). Wall pairs take wallPressureDifference. Shared by the passes that
// take the sum on their own (pressureGradient) and inside another pass over the same pairs (the
// correction matrices'). A particle without a fluid neighbour, a droplet, has no pressure gradient:
// the wall rule's p_w - p_i = rho0 g . (x_w - x_i) stands for the fluid between the particle and the
// wall, and with none there it held the droplet in the air against gravity anywhere within a support
// of a wall (docs/theory.md 9.3 "Droplets"); wall contact stops it at the wall instead.
class PressureGradientSum {
public:
  PressureGradientSum(const IsphContext &ctx, const double *field, std::size_t i)
      : ctx_(ctx), field_(field), F_(ctx.pairs->f.data()), kind_(ctx.store->integer(ctx.f->kind)), i_(i) {}
  void add(std::int64_t e, std::size_t j, const double *xij) {
    const bool fluid = kind_[j] == kFluid;
    wall_ = wall_ || !fluid;
    fluid_ = fluid_ || fluid;
    const double dp = fluid ? field_[j] - field_[i_] : wallPressureDifference(ctx_, i_, j, xij);
    for (int a = 0; a < 3; ++a) sum_[a] += dp * F_[e] * xij[a];
  }
  void finish(const double *Li, double *grad) const {
    correctedKernelGradient(Li, ctx_.volume, sum_, grad);
    for (int a = fluid_ ? ctx_.config->dim : 0; a < 3; ++a) grad[a] = 0.0;
  }
  bool wallNeighbour() const { return wall_; } // whether any neighbour is not fluid

private:
  const IsphContext &ctx_;
  const double *field_, *F_;
  const std::int64_t *kind_;
  std::size_t i_;
  double sum_[3] = {0.0, 0.0, 0.0};
  bool wall_ = false, fluid_ = false;
};

// pressureGradient, with each_pair(e, j, x_ij) called for every pair e of i (a caller's sums over the
// same pairs, without a pass of their own)
template <class EachPair>
void pressureGradientWith(const IsphContext &ctx, std::size_t i, const double *field, double *grad,
                          bool *wall_neighbour, EachPair each_pair) {
  const NeighborList &p = *ctx.pairs;
  const double *x = ctx.store->real(ctx.f->position);
  PressureGradientSum gradient(ctx, field, i);
  for (auto e = p.begin(i); e < p.end(i); ++e) {
    const auto j = static_cast<std::size_t>(p.j[e]);
    double xij[3];
    pairVector(x, i, p.j[e], xij);
    gradient.add(e, j, xij);
    each_pair(e, j, xij);
  }
  gradient.finish(ctx.L + 9 * i, grad);
  if (wall_neighbour) *wall_neighbour = gradient.wallNeighbour();
}
} // namespace

void pressureGradient(const IsphContext &ctx, std::size_t i, const double *field, double *grad,
                      bool *wall_neighbour) {
  pressureGradientWith(ctx, i, field, grad, wall_neighbour, [](std::int64_t, std::size_t, const double *) {});
}

void removeOldPressureGradient(const IsphContext &ctx, double dt) {
  const Config &c = *ctx.config;
  ParticleStore &s = *ctx.store;
  double *vs = s.real(ctx.f->velocity_star);
  const double *v = s.real(ctx.f->velocity);
  const std::vector<double> &grad = ctx.old_pressure_gradient;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k)
    for (int a = 0; a < c.dim; ++a) vs[3 * ctx.fluid[k] + a] += dt / c.rho * grad[3 * k + a];
  // walls: v_wall + dt g, what their hydrostatic pressure projects back onto v_wall
  const std::int64_t *kind = s.integer(ctx.f->kind);
  for (std::size_t i = 0; i < s.numOwned(); ++i)
    if (kind[i] != kFluid)
      for (int a = 0; a < c.dim; ++a) vs[3 * i + a] = v[3 * i + a] + dt * c.gravity[a];
}

namespace {
// The tangential wall pressure comes from the gradient it helps to compute: one fixed-point pass from
// the hydrostatic rule's gradient (a second and a fourth pass changed the 2D Poiseuille wall friction
// by 0.1 %). Then p^n's gradient again with it, for the predictor; the PPE and the correction use the
// same tangential part (lagged at p^n). Free-surface particles keep rho0 g, the hydrostatic rule: a
// front's tip has a few neighbours and a gradient of little meaning, and carried onto the walls it fed
// itself (the column collapse's tip on the bed, 3 neighbours, threw itself at 46 m/s at step 410).
void tangentWallPressureGradient(IsphContext *ctx) {
  const Config &c = *ctx->config;
  const double *surface = ctx->store->real(ctx->f->free_surface);
  const double *pressure = ctx->store->real(ctx->f->pressure);
  ctx->wall_tangent_gradient.assign(3 * ctx->store->numLocal(), 0.0);
  for (std::size_t k = 0; k < ctx->fluid.size(); ++k) {
    const std::size_t i = ctx->fluid[k];
    for (int a = 0; a < 3; ++a)
      ctx->wall_tangent_gradient[3 * i + a] =
          surface[i] > 0.5 ? c.rho * c.gravity[a] : ctx->old_pressure_gradient[3 * k + a];
  }
  for (std::size_t k = 0; k < ctx->fluid.size(); ++k)
    pressureGradient(*ctx, ctx->fluid[k], pressure, &ctx->old_pressure_gradient[3 * k]);
}
} // namespace

void correctionsAndOldPressureGradient(IsphContext *ctx, const OperatorContext &op, std::vector<double> *L,
                                       std::size_t *singular) {
  const NeighborList &p = *ctx->pairs;
  const double *pressure = ctx->store->real(ctx->f->pressure);
  identityCorrections(p.numRows(), L);
  ctx->L = L->data(); // for the tangential wall rule's second gradient
  *singular = 0;
  ctx->old_pressure_gradient.assign(3 * ctx->fluid.size(), 0.0);
  ctx->wall_neighbour.assign(ctx->fluid.size(), 0);
  ctx->wall_tangent_gradient.clear(); // the first gradient takes the hydrostatic rule at walls
  for (std::size_t k = 0; k < ctx->fluid.size(); ++k) {
    const std::size_t i = ctx->fluid[k];
    PressureGradientSum gradient(*ctx, pressure, i);
    double *Li = &(*L)[9 * i];
    const bool invertible = correctionMatrix(op, i, Li, [&](std::int64_t e, const double *xij) {
      gradient.add(e, static_cast<std::size_t>(p.j[e]), xij);
    });
    if (!invertible) ++*singular;
    gradient.finish(Li, &ctx->old_pressure_gradient[3 * k]);
    ctx->wall_neighbour[k] = gradient.wallNeighbour();
  }
  if (ctx->config->wall_pressure == WallPressure::TangentExtrapolated) tangentWallPressureGradient(ctx);
}

void correctVelocity(const IsphContext &ctx, double dt, std::vector<ShiftSums> *shift_sums) {
  const Config &c = *ctx.config;
  ParticleStore &s = *ctx.store;
  const double *vs = s.real(ctx.f->velocity_star), *pressure = s.real(ctx.f->pressure);
  const double *surface = s.real(ctx.f->free_surface);
  double *v = s.real(ctx.f->velocity);
  if (shift_sums) shift_sums->assign(ctx.fluid.size(), ShiftSums{});
  const ShiftPairs shift_pairs(ctx);
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    double grad[3];
    if (shift_sums) {
      ShiftSums *sums = &(*shift_sums)[k];
      const bool interior = surface[i] < 0.5;
      pressureGradientWith(ctx, i, pressure, grad, nullptr,
                           [&](std::int64_t e, std::size_t j, const double *xij) {
                             const double r2 = xij[0] * xij[0] + xij[1] * xij[1] + xij[2] * xij[2];
                             shift_pairs.add(sums, interior, e, j, xij, r2);
                           });
    } else {
      pressureGradient(ctx, i, pressure, grad);
    }
    for (int a = 0; a < 3; ++a) v[3 * i + a] = a < c.dim ? vs[3 * i + a] - dt / c.rho * grad[a] : 0.0;
  }
}

std::size_t enforceWallContact(const IsphContext &ctx, double *impulse) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  ParticleStore &s = *ctx.store;
  const double *normal = s.real(ctx.f->wall_normal);
  const double *depth = s.real(ctx.f->wall_depth);
  double *v = s.real(ctx.f->velocity);
  const double *mass = s.real(ctx.f->mass);
  const double contact = 0.5 * c.dx;
  std::size_t count = 0;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    if (!ctx.mayTouchWall(k)) continue;
    const std::size_t i = ctx.fluid[k];
    // the nearest wall face among the wall neighbours
    double best = contact;
    int nearest = -1;
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      if (ctx.isFluid(j) || depth[j] <= 0.0) continue;
      double xij[3];
      ctx.pair(i, j, xij);
      const double facing = dot3(&normal[3 * j], xij);
      if (facing <= 0.0) continue; // the face of this wall particle looks away (boundary.hpp facesWall)
      const double d = facing - depth[j];
      if (d < best) {
        best = d;
        nearest = j;
      }
    }
    if (nearest < 0) continue;
    const double *n = &normal[3 * nearest];
    double rel[3];
    for (int a = 0; a < 3; ++a) rel[a] = v[3 * i + a] - v[3 * static_cast<std::size_t>(nearest) + a];
    const double vn = dot3(rel, n);
    if (vn >= 0.0) continue;
    for (int a = 0; a < c.dim; ++a) {
      v[3 * i + a] -= vn * n[a];
      impulse[a] += mass[i] * vn * n[a];
    }
    ++count;
  }
  return count;
}

void interpolateWallPressure(const IsphContext &ctx) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  ParticleStore &s = *ctx.store;
  double *pressure = s.real(ctx.f->pressure);
  const std::int64_t *kind = s.integer(ctx.f->kind);
  for (std::size_t i = 0; i < s.numOwned(); ++i) {
    if (kind[i] == kFluid) continue;
    double num = 0.0, den = 0.0;
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const int j = p.j[e];
      if (!ctx.isFluid(j)) continue;
      double xij[3];
      ctx.pair(i, j, xij);
      num += (pressure[j] + c.rho * dot3(c.gravity.data(), xij)) * p.w[e];
      den += p.w[e];
    }
    pressure[i] = den > 0 ? num / den : 0.0;
  }
}

} // namespace granular_isph
