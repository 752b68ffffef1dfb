// The walls far from the fluid (docs/theory.md 4), on 1 and 2 ranks: in a 2D dam break, after the
// column has fallen away from the top of the back wall, the walls without fluid in their cells have
// no pairs, some of them had fluid neighbours at the start, and every one of them has the density a
// whole search gives it now. (Here the fluid leaves a wall's support before its cells, so keeping the
// last computed density would pass too; the recorded dry density also holds where a particle leaves
// both within one step, which the test does not provoke.)
#include "granular_isph/boundary.hpp"
#include "granular_isph/neighbors.hpp"
#include "granular_isph/simulation.hpp"

#include <gtest/gtest.h>

#include <set>
#include <unistd.h>

using namespace granular_isph;

TEST(FarWalls, SkippedWallsHaveTheWholeSearchDensity) {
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
  c.output_dir = "/tmp/granular_isph_test_far_walls_" + std::to_string(getppid());
  c.output_interval = 1e9;
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  // the walls with a fluid neighbour at the start (the whole first search)
  std::set<std::int64_t> wet;
  {
    const std::int64_t *kind = s.store().integer(s.fields().kind), *id = s.store().integer(s.fields().id);
    const NeighborList &p = s.neighbors();
    for (std::size_t i = 0; i < s.store().numOwned(); ++i)
      if (kind[i] == kWall)
        for (auto e = p.begin(i); e < p.end(i); ++e)
          if (kind[p.j[e]] == kFluid) wet.insert(id[i]);
  }
  std::vector<std::int64_t> wet_ids(wet.begin(), wet.end());
  int size;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  for (int step = 0; step < 100; ++step) ASSERT_EQ(s.step(), 0);
  // the whole search of the current store, and the density summation would give the skipped walls
  NeighborList whole;
  buildNeighborList(s.store(), s.fields().position, s.kernel(), &s.domain().grid(), &whole,
                    [](std::size_t, std::size_t) {});
  const std::int64_t *kind = s.store().integer(s.fields().kind), *id = s.store().integer(s.fields().id);
  const double *mass = s.store().real(s.fields().mass), *rho = s.store().real(s.fields().density);
  const double w0 = s.kernel().value(0.0), scale = latticeKernelSum(s.kernel(), c.dx);
  long long counts[3] = {0, 0, 0}; // skipped walls, of them wet at the start, compared
  double worst = 0.0;
  // every rank's wet walls (a wall migrates only with a repartition; gather them all the same)
  int local_wet = static_cast<int>(wet_ids.size());
  std::vector<int> per_rank(size), offsets(size + 1, 0);
  MPI_Allgather(&local_wet, 1, MPI_INT, per_rank.data(), 1, MPI_INT, PETSC_COMM_WORLD);
  for (int r = 0; r < size; ++r) offsets[r + 1] = offsets[r] + per_rank[r];
  std::vector<std::int64_t> all_wet(offsets[size]);
  MPI_Allgatherv(wet_ids.data(), local_wet, MPI_INT64_T, all_wet.data(), per_rank.data(), offsets.data(),
                 MPI_INT64_T, PETSC_COMM_WORLD);
  const std::set<std::int64_t> wet_all(all_wet.begin(), all_wet.end());
  for (std::size_t i = 0; i < s.store().numOwned(); ++i) {
    if (kind[i] != kWall || s.neighbors().count(i) > 0) continue;
    ++counts[0];
    counts[1] += wet_all.count(id[i]) > 0;
    bool dry_now = true;
    double sum = mass[i] * w0;
    for (auto e = whole.begin(i); e < whole.end(i); ++e) {
      dry_now = dry_now && kind[whole.j[e]] == kWall;
      sum += mass[whole.j[e]] * whole.w[e];
    }
    if (!dry_now) continue; // fluid came within reach during the step, after this step's search
    ++counts[2];
    worst = std::max(worst, std::fabs(rho[i] - sum / scale) / (sum / scale));
  }
  MPI_Allreduce(MPI_IN_PLACE, counts, 3, MPI_LONG_LONG, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &worst, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  EXPECT_GT(counts[0], 100) << "walls skipped by the search";
  EXPECT_GT(counts[1], 0) << "no skipped wall had fluid neighbours at the start: the dry density is untested";
  EXPECT_GT(counts[2], counts[0] / 2);
  EXPECT_LE(worst, 1e-14);
  int rank;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  if (rank == 0)
    std::printf("measured: 2D dam break after 100 steps: %lld walls skipped, %lld of them wet at the start, "
                "largest relative density difference to the whole search %.1e over %lld\n",
                counts[0], counts[1], worst, counts[2]);
}
