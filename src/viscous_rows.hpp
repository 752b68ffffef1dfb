#pragma once
// The rows of the viscous predictor (eq. 8), one per fluid particle, handed to a sink: the assembled
// matrix (assembleViscousRows) and the matrix-free Jacobi solve (viscous_jacobi.cpp) are then the same
// equations, term for term and rounding for rounding. For row k (particle i = ctx.fluid[k]):
//   sink.row(k, i, entries, count, diagonal, shift, rhs)
//     entries[0 .. count): the fluid neighbours in pair order, {pair e, neighbour j, the matrix entry
//     -V dt a_ij}; diagonal: component 0's a_ii; shift[d]: component d's a_ii minus it; rhs[d]:
//     component d's right-hand side (d < dim)
// A row's entries are handed over together, so that a sink's sums stay in registers: stores through
// the sink's own pointers, made per pair, could alias its members and made the compiler keep them in
// memory (a store-to-load chain a pair).
// The wall terms are those documented at assembleViscousRows (viscous_solver.hpp).
#include "granular_isph/boundary.hpp"
#include "granular_isph/isph_context.hpp"
#include "granular_isph/rheology.hpp"

#include <cmath>
#include <vector>

namespace granular_isph {

struct ViscousEntry {
  std::int64_t pair;
  int neighbour;
  double value;
};

template <class Sink>
void forEachViscousRow(const IsphContext &ctx, double dt, Sink &sink) {
  const Config &c = *ctx.config;
  const NeighborList &p = *ctx.pairs;
  const ParticleStore &s = *ctx.store;
  const double *x = s.real(ctx.f->position), *v = s.real(ctx.f->velocity);
  const double *lagged = s.real(ctx.f->velocity_star);
  const double *normal = s.real(ctx.f->wall_normal), *depth = s.real(ctx.f->wall_depth);
  const bool no_slip = c.wall_slip == WallSlip::NoSlip;
  const int dim = c.dim;
  const double V = ctx.volume;
  // the hot loop's arrays in locals: the sink's stores would make the compiler reload them through ctx
  // for every pair
  const std::int64_t *kind = s.integer(ctx.f->kind);
  const int *neighbour = p.j.data();
  const double *F = p.f.data();
  const double laplacian_scale = ctx.laplacian_scale, eta2 = ctx.eta2;
  std::vector<ViscousEntry> entries;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    // wall sums of the tangential term dt a beta (I - n n)(v_i - v_w): its diagonal part per component,
    // and the cross-component part, which goes to the right-hand side with the lagged velocity
    double diag = 1.0, wall[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, wall_rhs[3] = {0, 0, 0};
    double implicit[3] = {0, 0, 0}; // the implicit diagonal D of the wall term per component
    const std::int64_t begin = p.begin(i), end = p.end(i);
    if (entries.size() < static_cast<std::size_t>(end - begin))
      entries.resize(static_cast<std::size_t>(end - begin));
    std::size_t count = 0;
    for (auto e = begin; e < end; ++e) {
      const int j = neighbour[e];
      // as ctx.pair, ctx.laplacianWeight and ctx.pairNu
      double xij[3], r2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        xij[a] = x[3 * i + a] - x[3 * static_cast<std::size_t>(j) + a];
        r2 += xij[a] * xij[a];
      }
      const bool fluid = kind[j] == kFluid;
      const double nu_ij = !ctx.viscosity ? c.nu
                           : fluid ? pairViscosity(c.rheo.viscosity_mean, ctx.viscosity[i], ctx.viscosity[j])
                                   : ctx.viscosity[i];
      const double a = nu_ij * (-2.0 * laplacian_scale * V * F[e] * r2 / (r2 + eta2));
      if (fluid) {
        diag += dt * a;
        entries[count++] = {e, j, -V * dt * a};
      } else if (no_slip) {
        const double *n = &normal[3 * j];
        const double w = dt * a * noSlipFactor(&x[3 * i], &x[3 * j], n, depth[j], c.wall_beta_max, c.dx);
        double vt[3];
        tangentialPart(n, &v[3 * j], vt);
        const double n1 = std::fabs(n[0]) + std::fabs(n[1]) + std::fabs(n[2]);
        for (int b = 0; b < 3; ++b) {
          wall_rhs[b] += w * vt[b];
          for (int d = 0; d < 3; ++d) wall[b][d] += w * ((b == d ? 1.0 : 0.0) - n[b] * n[d]);
          // D_b = W_bb + sum_{d != b} |W_bd|: D - W is diagonally dominant, hence >= 0, so lagging it
          // keeps every mode's amplification in (0, 1] (exact, W = D, for walls along the axes)
          implicit[b] += w * (1.0 - n[b] * n[b] + std::fabs(n[b]) * (n1 - std::fabs(n[b])));
        }
      }
    }
    const double *grad_p = &ctx.old_pressure_gradient[3 * k];
    double shift[3] = {0, 0, 0}, rhs[3] = {0, 0, 0};
    for (int d = 0; d < dim; ++d) {
      shift[d] = V * (implicit[d] - implicit[0]);
      // the rest, (D - W) v, with the lagged velocity
      double cross = implicit[d] * lagged[3 * i + d];
      for (int b = 0; b < dim; ++b) cross -= wall[d][b] * lagged[3 * i + b];
      rhs[d] = V * (v[3 * i + d] + dt * (c.gravity[d] - grad_p[d] / c.rho) + wall_rhs[d] + cross);
    }
    // the matrix is component 0's; the others differ from it on the diagonal only
    sink.row(k, i, entries.data(), count, V * (diag + implicit[0]), shift, rhs);
  }
}

} // namespace granular_isph
