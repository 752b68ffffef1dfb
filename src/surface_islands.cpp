#include "granular_isph/surface_islands.hpp"

#include "granular_isph/particles.hpp"

#include <vector>

namespace granular_isph {

std::size_t propagateAnchors(const NeighborList &pairs, const std::int64_t *kind, const double *surface,
                             std::size_t num_owned, double *anchored) {
  std::vector<std::size_t> queue;
  std::size_t added = 0;
  // seeds: flagged particles and those touching a ghost anchored on its rank. (An owned anchored
  // neighbour needs no test: the search below reaches every particle next to one.)
  for (std::size_t i = 0; i < num_owned; ++i) {
    if (kind[i] != kFluid || anchored[i] > 0.5) continue;
    bool seed = surface[i] > 0.5;
    for (auto e = pairs.begin(i); !seed && e < pairs.end(i); ++e) {
      const auto j = static_cast<std::size_t>(pairs.j[e]);
      seed = j >= num_owned && kind[j] == kFluid && anchored[j] > 0.5;
    }
    if (!seed) continue;
    anchored[i] = 1.0;
    ++added;
    queue.push_back(i);
  }
  // breadth-first through the owned particles (owned pairs are listed both ways)
  while (!queue.empty()) {
    const std::size_t i = queue.back();
    queue.pop_back();
    for (auto e = pairs.begin(i); e < pairs.end(i); ++e) {
      const auto j = static_cast<std::size_t>(pairs.j[e]);
      if (j >= num_owned || kind[j] != kFluid || anchored[j] > 0.5) continue;
      anchored[j] = 1.0;
      ++added;
      queue.push_back(j);
    }
  }
  return added;
}

std::size_t flagUnanchored(const std::int64_t *kind, std::size_t num_owned, const double *anchored,
                           double *surface) {
  std::size_t count = 0;
  for (std::size_t i = 0; i < num_owned; ++i)
    if (kind[i] == kFluid && anchored[i] < 0.5) {
      surface[i] = 1.0;
      ++count;
    }
  return count;
}

} // namespace granular_isph
