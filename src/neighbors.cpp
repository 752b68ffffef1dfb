#include "granular_isph/neighbors.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_isph {

void buildNeighborList(const ParticleStore &store, int position, const Kernel &kernel, NeighborList *list) {
  const int d = kernel.dim();
  // Pairs at the support radius carry W = grad W = 0; cutting slightly inside it makes lattice pairs
  // at exactly the support (common at h/dx = 1.5) independent of the rounding of periodic shifts.
  const double support = kernel.support(), support2 = support * support * (1.0 - 1e-10);
  const std::size_t nlocal = store.numLocal(), nowned = store.numOwned();
  const double *x = store.real(position);
  list->offsets.assign(nowned + 1, 0);
  list->j.clear();
  list->w.clear();
  list->f.clear();
  if (nlocal == 0) return;
  // 1. a dense local cell grid of edge = support over the bounding box of the local particles
  double lo[3] = {0, 0, 0};
  int n[3] = {1, 1, 1};
  for (int a = 0; a < d; ++a) {
    double mn = std::numeric_limits<double>::max(), mx = std::numeric_limits<double>::lowest();
    for (std::size_t i = 0; i < nlocal; ++i) {
      mn = std::min(mn, x[3 * i + a]);
      mx = std::max(mx, x[3 * i + a]);
    }
    lo[a] = mn;
    n[a] = static_cast<int>((mx - mn) / support) + 1;
  }
  auto cellOf = [&](std::size_t i) {
    std::int64_t c[3] = {0, 0, 0};
    for (int a = 0; a < d; ++a)
      c[a] = std::min<std::int64_t>(n[a] - 1, static_cast<std::int64_t>((x[3 * i + a] - lo[a]) / support));
    return (c[2] * n[1] + c[1]) * n[0] + c[0];
  };
  const std::int64_t ncells = static_cast<std::int64_t>(n[0]) * n[1] * n[2];
  std::vector<std::int64_t> start(ncells + 1, 0);
  std::vector<std::int64_t> cell(nlocal);
  for (std::size_t i = 0; i < nlocal; ++i) ++start[(cell[i] = cellOf(i)) + 1];
  for (std::int64_t c = 0; c < ncells; ++c) start[c + 1] += start[c];
  std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
  std::vector<int> sorted(nlocal);
  for (std::size_t i = 0; i < nlocal; ++i) sorted[fill[cell[i]]++] = static_cast<int>(i);
  // 2. pairs of each owned particle, neighbour cells in lexicographic order
  list->j.reserve(nowned * (d == 2 ? 30 : 110));
  for (std::size_t i = 0; i < nowned; ++i) {
    const std::int64_t ci = cell[i];
    const int cx = static_cast<int>(ci % n[0]), cy = static_cast<int>((ci / n[0]) % n[1]),
              cz = static_cast<int>(ci / (static_cast<std::int64_t>(n[0]) * n[1]));
    for (int z = std::max(0, cz - 1); z <= std::min(n[2] - 1, cz + 1); ++z)
      for (int y = std::max(0, cy - 1); y <= std::min(n[1] - 1, cy + 1); ++y)
        for (int xx = std::max(0, cx - 1); xx <= std::min(n[0] - 1, cx + 1); ++xx) {
          const std::int64_t c = (static_cast<std::int64_t>(z) * n[1] + y) * n[0] + xx;
          for (std::int64_t k = start[c]; k < start[c + 1]; ++k) {
            const int jj = sorted[k];
            if (static_cast<std::size_t>(jj) == i) continue;
            double r2 = 0;
            for (int a = 0; a < d; ++a) {
              const double dxa = x[3 * i + a] - x[3 * jj + a];
              r2 += dxa * dxa;
            }
            if (r2 >= support2) continue;
            const double r = std::sqrt(r2);
            list->j.push_back(jj);
            list->w.push_back(kernel.value(r));
            list->f.push_back(kernel.gradientFactor(r));
          }
        }
    list->offsets[i + 1] = static_cast<std::int64_t>(list->j.size());
  }
}

} // namespace granular_isph
