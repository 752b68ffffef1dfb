// The anchor search of the PPE's well-posedness (surface_islands.hpp): a group of fluid particles is
// anchored through a flagged particle of its own or a ghost anchored on its rank, and only then; the
// rest are flagged.
#include "granular_isph/particles.hpp"
#include "granular_isph/surface_islands.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <utility>
#include <vector>

using namespace granular_isph;

namespace {
// Owned particles 0..num_owned-1 and ghosts after them; `edges` are pairs between owned particles
// (listed both ways) or from an owned particle to a ghost (listed from the owned one only).
NeighborList listOf(std::size_t num_owned, const std::vector<std::pair<int, int>> &edges) {
  std::vector<std::vector<int>> rows(num_owned);
  for (auto [a, b] : edges) {
    rows[static_cast<std::size_t>(a)].push_back(b);
    if (static_cast<std::size_t>(b) < num_owned) rows[static_cast<std::size_t>(b)].push_back(a);
  }
  NeighborList list;
  list.offsets.assign(1, 0);
  for (const auto &r : rows) {
    list.j.insert(list.j.end(), r.begin(), r.end());
    list.offsets.push_back(static_cast<std::int64_t>(list.j.size()));
  }
  return list;
}
} // namespace

TEST(SurfaceIslands, AnchorsThroughFlaggedParticlesAndAnchoredGhostsOnly) {
  // owned: A = 0-1-2 (1 flagged), B = 3-4 (4 next to the anchored ghost 8), C = 5-6 (6 next to the
  // unanchored ghost 9), D = 7 (next to the wall particle 10 only); ghosts 8, 9 fluid, 10 wall
  const std::size_t num_owned = 8;
  const NeighborList pairs = listOf(num_owned, {{0, 1}, {1, 2}, {3, 4}, {4, 8}, {5, 6}, {6, 9}, {7, 10}});
  const std::vector<std::int64_t> kind = {kFluid, kFluid, kFluid, kFluid, kFluid, kFluid,
                                          kFluid, kFluid, kFluid, kFluid, kWall};
  std::vector<double> surface(11, 0.0), anchored(11, 0.0);
  surface[1] = 1.0;
  anchored[8] = 1.0; // as the last exchange of marks left it
  EXPECT_EQ(propagateAnchors(pairs, kind.data(), surface.data(), num_owned, 0.0, anchored.data()), 5u);
  const std::vector<double> expected = {1, 1, 1, 1, 1, 0, 0, 0};
  for (std::size_t i = 0; i < num_owned; ++i) EXPECT_EQ(anchored[i], expected[i]) << "particle " << i;
  // a second round finds nothing new; the unanchored groups are flagged
  EXPECT_EQ(propagateAnchors(pairs, kind.data(), surface.data(), num_owned, 0.0, anchored.data()), 0u);
  EXPECT_EQ(flagUnanchored(kind.data(), num_owned, anchored.data(), surface.data()), 3u);
  EXPECT_EQ(surface[5], 1.0);
  EXPECT_EQ(surface[6], 1.0);
  EXPECT_EQ(surface[7], 1.0);
  EXPECT_EQ(surface[0], 0.0);
  // once the ghost 9 is anchored (a later round), C follows
  anchored[9] = 1.0;
  std::fill(surface.begin(), surface.end(), 0.0);
  surface[1] = 1.0;
  EXPECT_EQ(propagateAnchors(pairs, kind.data(), surface.data(), num_owned, 0.0, anchored.data()), 2u);
  EXPECT_EQ(anchored[5], 1.0);
  EXPECT_EQ(anchored[7], 0.0);
}

TEST(SurfaceIslands, WeakPairsDoNotAnchor) {
  // owned: 0 flagged; 1 next to 0 only through a pair at the edge of the support (-f = 0.01); 2 close
  // to 1 (-f = 1); 3 close to 0 (-f = 1); ghost 4 anchored, linked weakly to 2
  const std::size_t num_owned = 4;
  NeighborList pairs = listOf(num_owned, {{0, 1}, {1, 2}, {0, 3}, {2, 4}});
  // listOf's order: row 0 {1, 3}, row 1 {0, 2}, row 2 {1, 4}, row 3 {0}
  pairs.f = {-0.01, -1.0, -0.01, -1.0, -1.0, -0.01, -1.0};
  const std::vector<std::int64_t> kind(5, kFluid);
  std::vector<double> surface(5, 0.0), anchored(5, 0.0);
  surface[0] = 1.0;
  anchored[4] = 1.0;
  // every pair links (min_link 0): all four anchored
  EXPECT_EQ(propagateAnchors(pairs, kind.data(), surface.data(), num_owned, 0.0, anchored.data()), 4u);
  // only pairs with -f >= 0.5 link: 1 and 2 hang on weak pairs, to 0 and to the ghost
  std::fill(anchored.begin(), anchored.begin() + num_owned, 0.0);
  EXPECT_EQ(propagateAnchors(pairs, kind.data(), surface.data(), num_owned, 0.5, anchored.data()), 2u);
  EXPECT_EQ(anchored[0], 1.0);
  EXPECT_EQ(anchored[3], 1.0);
  EXPECT_EQ(anchored[1], 0.0);
  EXPECT_EQ(anchored[2], 0.0);
  EXPECT_EQ(flagUnanchored(kind.data(), num_owned, anchored.data(), surface.data()), 2u);
  EXPECT_EQ(surface[1], 1.0);
  EXPECT_EQ(surface[2], 1.0);
}

TEST(SurfaceIslands, ClosureAlongAPathThatTurnsInStorageOrder) {
  // the flagged particle 2 reaches the others only along 2-5-0-4-1-3, which runs against the storage
  // order at every step: one sweep each way cannot anchor them all, the sweeps must repeat
  const std::size_t num_owned = 7;
  const NeighborList pairs = listOf(num_owned, {{2, 5}, {5, 0}, {0, 4}, {4, 1}, {1, 3}, {6, 6}});
  const std::vector<std::int64_t> kind(num_owned, kFluid);
  std::vector<double> surface(num_owned, 0.0), anchored(num_owned, 0.0);
  surface[2] = 1.0;
  EXPECT_EQ(propagateAnchors(pairs, kind.data(), surface.data(), num_owned, 0.0, anchored.data()), 6u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(anchored[i], 1.0) << "particle " << i;
  EXPECT_EQ(anchored[6], 0.0); // linked to itself only
}
