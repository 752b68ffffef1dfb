#include "granular_isph/viscous_jacobi.hpp"

#include "viscous_rows.hpp"

#include <algorithm>
#include <cmath>

namespace granular_isph {

namespace {
// the last part of a row's sweep: out = s / a_ii, r = s - a_ii x_i with s = b_i + sum_j (-a_ij) x_j
void finishRow(const ViscousJacobiSystem &system, std::size_t k, int dim, const double *s, const double *x_i,
               double *out, JacobiSweepNorms *norms) {
  for (int d = 0; d < dim; ++d) {
    const double a_ii = system.diagonal[3 * k + d], r = s[d] - a_ii * x_i[d], x_new = s[d] / a_ii;
    const double change = x_new - x_i[d];
    out[3 * k + d] = x_new;
    norms->residual2[d] += r * r;
    norms->rhs2[d] += system.rhs[3 * k + d] * system.rhs[3 * k + d];
    norms->change_max[d] = std::max(norms->change_max[d], std::fabs(change));
    norms->change2[d] += change * change;
  }
}
} // namespace

void buildViscousJacobiSystem(const IsphContext &ctx, double dt, const double *x0, bool keep_coefficients,
                              ViscousJacobiSystem *system, double *out, JacobiSweepNorms *norms) {
  const int dim = ctx.config->dim;
  if (keep_coefficients)
    system->coefficient.resize(ctx.pairs->j.size());
  else
    system->coefficient.clear(); // (the capacity stays: a later step that keeps them does not fault again)
  system->diagonal.assign(3 * ctx.fluid.size(), 1.0);
  system->rhs.assign(3 * ctx.fluid.size(), 0.0);
  system->min_margin = 1.0;
  system->off_squared = 0.0;
  system->off_max = 0.0;
  struct JacobiRows {
    ViscousJacobiSystem *sys;
    const NeighborList *pairs;
    const double *x;
    double *out;
    JacobiSweepNorms *norms;
    int dim;
    void row(std::size_t k, std::size_t i, const ViscousEntry *entries, std::size_t count, double diagonal,
             const double *shift, const double *b) {
      double *coefficient = sys->coefficient.empty() ? nullptr : sys->coefficient.data();
      // only the fluid rows' pairs are read, and they are cleared here: no pass over the whole list
      if (coefficient) std::fill(coefficient + pairs->begin(i), coefficient + pairs->end(i), 0.0);
      double off = 0.0, s[3] = {0, 0, 0}; // sum_j |a_ij| and sum_j (-a_ij) x_j
      for (std::size_t q = 0; q < count; ++q) {
        const double c = -entries[q].value;
        if (coefficient) coefficient[entries[q].pair] = c;
        off += c;
        const double *xj = &x[3 * static_cast<std::size_t>(entries[q].neighbour)];
        s[0] += c * xj[0];
        s[1] += c * xj[1];
        s[2] += c * xj[2];
      }
      for (int d = 0; d < dim; ++d) {
        const double a_ii = diagonal + shift[d];
        sys->diagonal[3 * k + d] = a_ii;
        sys->rhs[3 * k + d] = b[d];
        sys->min_margin = std::min(sys->min_margin, a_ii > 0 ? (a_ii - off) / a_ii : -1.0);
        s[d] += b[d];
      }
      sys->off_squared += off * off;
      sys->off_max = std::max(sys->off_max, off);
      finishRow(*sys, k, dim, s, &x[3 * i], out, norms);
    }
  } sink{system, ctx.pairs, x0, out, norms, dim};
  forEachViscousRow(ctx, dt, sink);
}

void viscousJacobiSweep(const IsphContext &ctx, const ViscousJacobiSystem &system, const double *x,
                        double *out, JacobiSweepNorms *norms) {
  const NeighborList &p = *ctx.pairs;
  const int *neighbour = p.j.data();
  const double *c = system.coefficient.data();
  const int dim = ctx.config->dim;
  for (std::size_t k = 0; k < ctx.fluid.size(); ++k) {
    const std::size_t i = ctx.fluid[k];
    // sum_j (-a_ij) x_j over all pairs (the coefficient is 0 for the ones that are not unknowns, and
    // adding 0 changes no sum), then b_i: the build's order, so a sweep that reads the kept coefficients
    // and one that builds the rows again give the same bits
    double s[3] = {0, 0, 0};
    for (auto e = p.begin(i); e < p.end(i); ++e) {
      const double *xj = &x[3 * static_cast<std::size_t>(neighbour[e])];
      s[0] += c[e] * xj[0];
      s[1] += c[e] * xj[1];
      s[2] += c[e] * xj[2];
    }
    for (int d = 0; d < dim; ++d) s[d] += system.rhs[3 * k + d];
    finishRow(system, k, dim, s, &x[3 * i], out, norms);
  }
}

} // namespace granular_isph
