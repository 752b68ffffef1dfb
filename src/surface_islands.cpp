#include "granular_isph/surface_islands.hpp"

#include "granular_isph/particles.hpp"

namespace granular_isph {

std::size_t propagateAnchors(const NeighborList &pairs, const std::int64_t *kind, const double *surface,
                             std::size_t num_owned, double min_link, double *anchored) {
  const int *neighbour = pairs.j.data();
  const double *f = pairs.f.data();
  const std::int64_t *offsets = pairs.offsets.data();
  std::size_t added = 0;
  for (std::size_t i = 0; i < num_owned; ++i)
    if (kind[i] == kFluid && anchored[i] < 0.5 && surface[i] > 0.5) {
      anchored[i] = 1.0;
      ++added;
    }
  // The closure by sweeps through the particles in storage order instead of a breadth-first search:
  // a particle is anchored when a linked fluid neighbour (owned, or a ghost anchored on its rank) is,
  // until a sweep anchors none. Every anchored particle's linked neighbours end anchored either way,
  // so the set is the search's; but a sweep reads the pair list in order, where the search's queue
  // jumped through it and waited on memory for nearly every row (58 % of its samples on one load).
  // The first sweep runs downwards: the particles are stored by cells with z slowest, and free
  // surfaces lie mostly on top, so it anchors nearly everything; the next ones read only the pairs
  // of the particles still unanchored. A row is read from the side the sweep comes from (a row's
  // owned neighbours are in storage order), where its anchored neighbours are.
  auto linked = [&](std::int64_t e) {
    const auto j = static_cast<std::size_t>(neighbour[e]);
    return anchored[j] > 0.5 && kind[j] == kFluid && (min_link <= 0.0 || -f[e] >= min_link);
  };
  auto visit = [&](std::size_t i, bool downwards) {
    if (kind[i] != kFluid || anchored[i] > 0.5) return false;
    bool found = false;
    if (downwards)
      for (std::int64_t e = offsets[i + 1]; !found && e-- > offsets[i];) found = linked(e);
    else
      for (std::int64_t e = offsets[i]; !found && e < offsets[i + 1]; ++e) found = linked(e);
    if (!found) return false;
    anchored[i] = 1.0;
    ++added;
    return true;
  };
  for (bool downwards = true, changed = true; changed; downwards = !downwards) {
    changed = false;
    if (downwards)
      for (std::size_t i = num_owned; i-- > 0;) changed |= visit(i, true);
    else
      for (std::size_t i = 0; i < num_owned; ++i) changed |= visit(i, false);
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
