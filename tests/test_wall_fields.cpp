// The walls' density and pressure from the fluid's side (wall_fields.hpp, docs/theory.md 4), on 1 and 2
// ranks: in a 2D dam break after 60 steps, when the column has spread along the bottom and fallen away
// from the top of the back wall, the walls have no pairs of their own, and completeWallFields gives
// every wall the density and Shepard pressure its own row in a whole search gives it.
#include "granular_isph/boundary.hpp"
#include "granular_isph/neighbors.hpp"
#include "granular_isph/simulation.hpp"
#include "test_channel.hpp"

#include <gtest/gtest.h>

using namespace granular_isph;

TEST(WallFields, FromTheFluidSideEqualTheWallsOwnRows) {
  Config c;
  c.dim = 2;
  c.dx = 0.01;
  c.nu = 1e-6;
  c.dt = 0.002;
  c.gravity = {0.0, -9.81, 0.0};
  c.domain_given = true;
  c.domain_lo = {-0.04, -0.04, 0};
  c.domain_hi = {0.44, 0.3, 0};
  BoxPrimitive fluid;
  fluid.lo = {0, 0, 0};
  fluid.hi = {0.1, 0.2, 0};
  c.boxes.push_back(fluid);
  BoxPrimitive walls;
  walls.family = BoxPrimitive::Family::Wall;
  walls.kind = kWall;
  walls.lo = {0, 0, 0};
  walls.hi = {0.4, 0.25, 0};
  walls.faces = {true, true, true, false, false, false};
  c.boxes.push_back(walls);
  c.output_dir = scratchDir("wall_fields");
  c.output_interval = 1e9;
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  for (int step = 0; step < 60; ++step) ASSERT_EQ(s.step(), 0);
  ASSERT_EQ(s.completeWallFields(), 0);
  // each wall's own row in a whole search of the current store
  NeighborList whole;
  buildNeighborList(s.store(), s.fields().position, s.kernel(), &s.domain().grid(), &whole,
                    [](std::size_t, std::size_t) {});
  const std::int64_t *kind = s.store().integer(s.fields().kind);
  const double *mass = s.store().real(s.fields().mass), *rho = s.store().real(s.fields().density);
  const double *p = s.store().real(s.fields().pressure), *x = s.store().real(s.fields().position);
  const double w0 = s.kernel().value(0.0), scale = latticeKernelSum(s.kernel(), c.dx);
  const double p_scale = c.rho * 9.81 * 0.2; // the column's hydrostatic pressure at its foot
  long long counts[3] = {0, 0, 0}; // walls, of them with rows in the step's list, with fluid neighbours
  double worst[2] = {0.0, 0.0};    // relative density difference, pressure difference / p_scale
  for (std::size_t w = 0; w < s.store().numOwned(); ++w) {
    if (kind[w] != kWall) continue;
    ++counts[0];
    counts[1] += s.neighbors().count(w) > 0;
    double sum = mass[w] * w0, num = 0.0, den = 0.0;
    for (auto e = whole.begin(w); e < whole.end(w); ++e) {
      const auto j = static_cast<std::size_t>(whole.j[e]);
      sum += mass[j] * whole.w[e];
      if (kind[j] != kFluid) continue;
      num += (p[j] + c.rho * c.gravity[1] * (x[3 * w + 1] - x[3 * j + 1])) * whole.w[e];
      den += whole.w[e];
    }
    counts[2] += den > 0;
    worst[0] = std::max(worst[0], std::fabs(rho[w] - sum / scale) / (sum / scale));
    worst[1] = std::max(worst[1], std::fabs(p[w] - (den > 0 ? num / den : 0.0)) / p_scale);
  }
  MPI_Allreduce(MPI_IN_PLACE, counts, 3, MPI_LONG_LONG, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, worst, 2, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  EXPECT_GT(counts[0], 250) << "walls";
  EXPECT_EQ(counts[1], 0) << "walls with rows of their own after the first search";
  EXPECT_GT(counts[2], 40) << "wet walls: the fluid's part is untested";
  EXPECT_LE(worst[0], 1e-14);
  EXPECT_LE(worst[1], 1e-13);
  int rank;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  if (rank == 0)
    std::printf("measured: 2D dam break after 60 steps: %lld walls (%lld wet), none with rows of its own; "
                "largest difference to their own rows: density %.1e (relative), pressure %.1e rho g H\n",
                counts[0], counts[2], worst[0], worst[1]);
}
