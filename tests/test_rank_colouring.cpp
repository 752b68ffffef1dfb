// The colours of the ranks that order the SSOR sweep across ranks (block_ssor_cg.cpp): coupled ranks
// never share a colour (else their interface rows would be swept at once, reading each other's old
// values, and the sweep would not be one global Gauss-Seidel order), greedy in rank order, and a
// coupling listed by only one of the two ranks counts.
#include "granular_isph/rank_colouring.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

using namespace granular_isph;

namespace {
void expectProper(const std::vector<std::vector<int>> &neighbours, const std::vector<int> &colour) {
  for (std::size_t r = 0; r < neighbours.size(); ++r)
    for (int s : neighbours[r]) EXPECT_NE(colour[r], colour[s]) << "ranks " << r << " and " << s;
}
} // namespace

TEST(RankColouring, SlabsAlternateTwoColours) {
  // METIS's cut of a long flume: each rank coupled to the next only
  const std::vector<std::vector<int>> path = {{1}, {0, 2}, {1, 3}, {2}};
  const std::vector<int> colour = greedyRankColours(path);
  EXPECT_EQ(colour, (std::vector<int>{0, 1, 0, 1}));
  expectProper(path, colour);
}

TEST(RankColouring, OddRingNeedsThreeColours) {
  const std::vector<std::vector<int>> ring = {{1, 4}, {0, 2}, {1, 3}, {2, 4}, {3, 0}};
  const std::vector<int> colour = greedyRankColours(ring);
  expectProper(ring, colour);
  EXPECT_EQ(*std::max_element(colour.begin(), colour.end()), 2);
}

TEST(RankColouring, CouplingListedByOneRankOnlyCounts) {
  // rank 2 lists rank 0, rank 0 does not list rank 2 (rows of 2 read columns of 0 only)
  const std::vector<std::vector<int>> one_way = {{1}, {0}, {0}};
  const std::vector<int> colour = greedyRankColours(one_way);
  expectProper({{1, 2}, {0}, {0}}, colour);
  EXPECT_EQ(colour, (std::vector<int>{0, 1, 1}));
}

TEST(RankColouring, UncoupledRanksAllColourZero) {
  EXPECT_EQ(greedyRankColours({{}, {}, {}}), (std::vector<int>{0, 0, 0}));
}
