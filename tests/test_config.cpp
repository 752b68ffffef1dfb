// The cell grid (edge >= support, periodic wrap) and the lattice of box primitives (wall layers,
// open faces, corners filled once).
#include "granular_isph/cell_grid.hpp"
#include "granular_isph/scene.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace granular_isph;

TEST(CellGrid, EdgeIsAtLeastTheSupportAndTilesTheDomain) {
  const CellGrid g(2, {0, 0, 0}, {1.0, 0.5, 0}, {true, false, false}, 0.03);
  EXPECT_EQ(g.counts()[0], 33);
  EXPECT_EQ(g.counts()[1], 16);
  EXPECT_GE(g.edge()[0], 0.03);
  EXPECT_NEAR(g.edge()[0] * g.counts()[0], 1.0, 1e-14);
  std::int64_t k;
  std::array<int, 3> image;
  // periodic in x: the left neighbour of cell 0 is the last cell, seen shifted by +L
  ASSERT_TRUE(g.neighbour({0, 3, 0}, {-1, 0, 0}, &k, &image));
  EXPECT_EQ(g.coordsOfIndex(k)[0], 32);
  EXPECT_EQ(image[0], 1);
  // not periodic in y
  EXPECT_FALSE(g.neighbour({0, 0, 0}, {0, -1, 0}, &k, &image));
  const double outside[3] = {2.0, -1.0, 0.0};
  EXPECT_EQ(g.coordsOf(outside)[0], 32);
  EXPECT_EQ(g.coordsOf(outside)[1], 0);
}

TEST(Scene, WallBoxLayersFillCornersOnceAndLeaveOpenFacesOpen) {
  BoxPrimitive tank;
  tank.family = BoxPrimitive::Family::Wall;
  tank.lo = {0, 0, 0};
  tank.hi = {0.1, 0.05, 0};
  tank.layers = 3;
  tank.faces = {true, true, true, false, false, false}; // open top (+y)
  const double dx = 0.01;
  const Lattice l = primitiveLattice(tank, 2, dx);
  EXPECT_EQ(l.n[0], 16); // 10 + 3 + 3
  EXPECT_EQ(l.n[1], 8);  // 5 + 3 below
  int kept = 0;
  for (int y = 0; y < l.n[1]; ++y)
    for (int x = 0; x < l.n[0]; ++x) {
      const double p[3] = {l.origin[0] + x * dx, l.origin[1] + y * dx, 0};
      kept += keepLatticePoint(tank, 2, p);
    }
  // bottom 16 x 3 plus two sides 3 x 5
  EXPECT_EQ(kept, 16 * 3 + 2 * 3 * 5);
}
