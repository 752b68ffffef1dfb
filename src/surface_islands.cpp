#include "granular_isph/surface_islands.hpp"

#include "granular_isph/particles.hpp"

#include <vector>

namespace granular_isph {

std::size_t propagateAnchors(const NeighborList &pairs, const std::int64_t *kind, const double *surface,
                             std::size_t num_owned, double min_link, double *anchored) {
  auto links = [&](std::int64_t e) { return min_link <= 0.0 || -pairs.f[e] >= min_link; };
  std::vector<std::size_t> queue;
  std::size_t added = 0;
  auto anchor = [&](std::size_t i) {
    anchored[i] = 1.0;
    ++added;
    queue.push_back(i);
  };
  // breadth-first through the owned particles (owned pairs are listed both ways)
  auto spread = [&] {
    while (!queue.empty()) {
      const std::size_t i = queue.back();
      queue.pop_back();
      for (auto e = pairs.begin(i); e < pairs.end(i); ++e) {
        const auto j = static_cast<std::size_t>(pairs.j[e]);
        // anchored first: in a connected flow nearly every neighbour already is, and that one test
        // then skips the pair
        if (anchored[j] > 0.5 || j >= num_owned || kind[j] != kFluid || !links(e)) continue;
        anchor(j);
      }
    }
  };
  // from the flagged particles first: in a connected flow that anchors nearly every particle, so the
  // search for anchored ghosts below reads the pairs of the few left, not of all
  for (std::size_t i = 0; i < num_owned; ++i)
    if (kind[i] == kFluid && anchored[i] < 0.5 && surface[i] > 0.5) anchor(i);
  spread();
  // then from the particles touching a ghost anchored on its rank (the same closure as seeding both
  // at once)
  for (std::size_t i = 0; i < num_owned; ++i) {
    if (kind[i] != kFluid || anchored[i] > 0.5) continue;
    bool seed = false;
    for (auto e = pairs.begin(i); !seed && e < pairs.end(i); ++e) {
      const auto j = static_cast<std::size_t>(pairs.j[e]);
      seed = j >= num_owned && kind[j] == kFluid && anchored[j] > 0.5 && links(e);
    }
    if (seed) anchor(i);
  }
  spread();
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
