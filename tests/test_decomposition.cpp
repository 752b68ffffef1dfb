// Decomposition on 1 and 2 ranks: every particle owned exactly once; every neighbour within the
// support of an owned particle present locally (checked against a brute-force search with periodic
// images), so neighbour counts equal those of 1 rank; halo gather/scatter; 200 steps of rigid
// rotation keep the id set and trigger a repartition on 2 ranks.
#include "granular_isph/simulation.hpp"
#include "test_channel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>

using namespace granular_isph;

namespace {
Config periodicChannel(int dim) {
  Config c;
  c.dim = dim;
  c.dx = dim == 2 ? 0.01 : 0.02;
  c.domain_given = true;
  c.domain_lo = {0, 0, 0};
  c.domain_hi = {0.3, 0.2, dim == 3 ? 0.2 : 0};
  c.periodic = {true, false, dim == 3};
  BoxPrimitive fluid;
  // three wall layers below and above the fluid
  fluid.lo = {0, 3 * c.dx, 0};
  fluid.hi = {0.3, 0.2 - 3 * c.dx, dim == 3 ? 0.2 : 0};
  c.boxes.push_back(fluid);
  BoxPrimitive walls;
  walls.family = BoxPrimitive::Family::Wall;
  walls.kind = kWall;
  walls.lo = fluid.lo;
  walls.hi = fluid.hi;
  walls.layers = 3;
  walls.faces = {false, false, true, true, false, false};
  c.boxes.push_back(walls);
  c.motion = Motion::None;
  c.output_dir = scratchDir("channel" + std::to_string(dim));
  c.output_interval = 1e9;
  c.t_end = 1.0;
  return c;
}

struct GlobalParticle {
  std::int64_t id;
  double x[3];
};

std::vector<GlobalParticle> gatherAll(const Simulation &s) {
  const auto &st = s.store();
  std::vector<GlobalParticle> mine(st.numOwned());
  for (std::size_t i = 0; i < st.numOwned(); ++i) {
    mine[i].id = st.integer(s.fields().id)[i];
    for (int a = 0; a < 3; ++a) mine[i].x[a] = st.real(s.fields().position)[3 * i + a];
  }
  int size;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  int n = static_cast<int>(mine.size() * sizeof(GlobalParticle));
  std::vector<int> counts(size), displs(size, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
  for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<GlobalParticle> all((displs[size - 1] + counts[size - 1]) / sizeof(GlobalParticle));
  MPI_Allgatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE,
                 PETSC_COMM_WORLD);
  return all;
}

class Decomposition : public ::testing::TestWithParam<int> {};
} // namespace

TEST_P(Decomposition, OwnershipIsUniqueAndNeighboursAreCompleteAndExact) {
  const int dim = GetParam();
  Simulation s(PETSC_COMM_WORLD, periodicChannel(dim));
  ASSERT_EQ(s.setUp(), 0);
  const auto all = gatherAll(s);
  std::vector<std::int64_t> ids;
  for (const auto &p : all) ids.push_back(p.id);
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(std::adjacent_find(ids.begin(), ids.end()), ids.end()) << "a particle is owned twice";
  EXPECT_EQ(static_cast<std::int64_t>(all.size()), s.migrationStats().total);
  // brute force with periodic minimum image
  const auto &g = s.domain().grid();
  const double support = s.kernel().support();
  const auto &st = s.store();
  const auto &nl = s.neighbors();
  const std::int64_t *id = st.integer(s.fields().id);
  std::int64_t pairs_local = 0, mismatches = 0;
  for (std::size_t i = 0; i < st.numOwned(); ++i) {
    const double *xi = st.real(s.fields().position) + 3 * i;
    std::vector<std::int64_t> expected, found;
    for (const auto &p : all) {
      if (p.id == id[i]) continue;
      double r2 = 0;
      for (int a = 0; a < dim; ++a) {
        double d = xi[a] - p.x[a];
        if (g.periodic()[a]) d -= g.length(a) * std::round(d / g.length(a));
        r2 += d * d;
      }
      if (r2 < support * support * (1.0 - 1e-10)) expected.push_back(p.id);
    }
    for (auto k = nl.begin(i); k < nl.end(i); ++k) found.push_back(id[nl.j[k]]);
    std::sort(expected.begin(), expected.end());
    std::sort(found.begin(), found.end());
    mismatches += expected != found;
    pairs_local += static_cast<std::int64_t>(found.size());
  }
  EXPECT_EQ(mismatches, 0);
  std::int64_t pairs = 0;
  MPI_Allreduce(&pairs_local, &pairs, 1, MPI_INT64_T, MPI_SUM, PETSC_COMM_WORLD);
  EXPECT_GT(pairs, 0);
  // the ghosts carry their owner's matrix row with their id
  EXPECT_GT(st.numGhosts(), 0u);
  {
    std::vector<std::int64_t> mine(2 * st.numOwned());
    for (std::size_t i = 0; i < st.numOwned(); ++i) {
      mine[2 * i] = id[i];
      mine[2 * i + 1] = st.integer(s.fields().global_row)[i];
    }
    int size;
    MPI_Comm_size(PETSC_COMM_WORLD, &size);
    int n = static_cast<int>(mine.size());
    std::vector<int> counts(size), displs(size, 0);
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
    for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
    std::vector<std::int64_t> pairs_all(displs[size - 1] + counts[size - 1]);
    MPI_Allgatherv(mine.data(), n, MPI_INT64_T, pairs_all.data(), counts.data(), displs.data(), MPI_INT64_T,
                   PETSC_COMM_WORLD);
    std::map<std::int64_t, std::int64_t> row_of;
    for (std::size_t k = 0; k < pairs_all.size(); k += 2) row_of[pairs_all[k]] = pairs_all[k + 1];
    std::int64_t wrong = 0;
    for (std::size_t g = st.numOwned(); g < st.numLocal(); ++g)
      wrong += row_of.at(id[g]) != st.integer(s.fields().global_row)[g];
    EXPECT_EQ(wrong, 0);
  }
}

TEST_P(Decomposition, HaloGatherAndScatterAddReachEveryCopy) {
  const int dim = GetParam();
  Simulation s(PETSC_COMM_WORLD, periodicChannel(dim));
  ASSERT_EQ(s.setUp(), 0);
  ParticleStore &st = s.store();
  const int probe = st.findReal("probe") >= 0 ? st.findReal("probe") : st.addReal("probe", 2, 0);
  double *v = st.real(probe);
  const std::int64_t *id = st.integer(s.fields().id);
  for (std::size_t i = 0; i < st.numOwned(); ++i) {
    v[2 * i] = static_cast<double>(id[i]);
    v[2 * i + 1] = -0.5 * static_cast<double>(id[i]);
  }
  ASSERT_EQ(s.halo().gatherReal(&st, probe), 0);
  v = st.real(probe);
  for (std::size_t g = st.numOwned(); g < st.numLocal(); ++g) {
    ASSERT_EQ(v[2 * g], static_cast<double>(id[g]));
    ASSERT_EQ(v[2 * g + 1], -0.5 * static_cast<double>(id[g]));
  }
  // each ghost adds 1 to its owner: the total equals the number of ghosts
  for (std::size_t i = 0; i < st.numLocal(); ++i) v[2 * i] = i < st.numOwned() ? 0.0 : 1.0;
  ASSERT_EQ(s.halo().scatterAddReal(&st, probe), 0);
  double owned_sum = 0, ghosts = static_cast<double>(st.numGhosts());
  for (std::size_t i = 0; i < st.numOwned(); ++i) owned_sum += st.real(probe)[2 * i];
  MPI_Allreduce(MPI_IN_PLACE, &owned_sum, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &ghosts, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  EXPECT_EQ(owned_sum, ghosts);
}

TEST(DecompositionMotion, RotationFor200StepsKeepsIdsAndRepartitions) {
  Config c;
  c.dim = 2;
  c.dx = 0.01;
  c.domain_given = true;
  c.domain_lo = {-0.5, -0.5, 0};
  c.domain_hi = {0.5, 0.5, 0};
  BoxPrimitive fluid;
  fluid.lo = {-0.25, -0.15, 0};
  fluid.hi = {0.25, 0.15, 0};
  c.boxes.push_back(fluid);
  c.motion = Motion::Rotation;
  c.motion_omega = 2.0 * M_PI;        // one turn per second
  c.motion_center = {-0.1, 0.0, 0.0}; // off-centre, so the block sweeps across the partition
  c.dt = 0.0025;                      // 200 steps = half a turn
  c.t_end = 0.5;
  c.repartition_threshold = 1.1;
  c.output_dir = scratchDir("rotation");
  c.output_interval = 1e9;
  c.log_interval = 1000;
  Simulation s(PETSC_COMM_WORLD, c);
  ASSERT_EQ(s.setUp(), 0);
  auto ids_of = [&]() {
    std::vector<std::int64_t> ids;
    for (const auto &p : gatherAll(s)) ids.push_back(p.id);
    std::sort(ids.begin(), ids.end());
    return ids;
  };
  const auto before = ids_of();
  const int partitions_before = s.domain().repartitionCount();
  for (int k = 0; k < 200; ++k) ASSERT_EQ(s.step(), 0);
  EXPECT_EQ(s.clock().step, 200);
  EXPECT_EQ(ids_of(), before);
  int size;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  if (size > 1) {
    EXPECT_GE(s.domain().repartitionCount() - partitions_before, 1);
  }
  EXPECT_EQ(s.migrationStats().lost, 0);
}

// A scene whose walls outnumber its fluid three to one, the fluid at one end (a flume's sand block
// and its wall): balancing particles alone puts the fluid on one rank; with -balance_fluid (the
// default) both the fluid and all particles are balanced.
TEST(Decomposition, BalancesTheFluidAsWellAsAllParticles) {
  int size;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  if (size != 2) GTEST_SKIP() << "needs 2 ranks";
  for (PetscBool balance : {PETSC_FALSE, PETSC_TRUE}) {
    Config c;
    c.dim = 2;
    c.dx = 0.01;
    c.domain_given = true;
    c.domain_lo = {0, 0, 0};
    c.domain_hi = {0.8, 0.2, 0};
    BoxPrimitive fluid;
    fluid.lo = {0, 0, 0};
    fluid.hi = {0.2, 0.2, 0};
    c.boxes.push_back(fluid);
    BoxPrimitive solid;
    solid.family = BoxPrimitive::Family::Solid;
    solid.kind = kWall;
    solid.lo = {0.2, 0, 0};
    solid.hi = {0.8, 0.2, 0};
    c.boxes.push_back(solid);
    c.motion = Motion::None;
    c.balance_fluid = balance;
    c.output_dir = scratchDir(balance ? "balanced" : "unbalanced");
    c.output_interval = 1e9;
    Simulation s(PETSC_COMM_WORLD, c);
    ASSERT_EQ(s.setUp(), 0);
    const auto &st = s.store();
    std::int64_t fluid_here = 0, fluid_total = 0, fluid_most = 0;
    for (std::size_t i = 0; i < st.numOwned(); ++i) fluid_here += st.integer(s.fields().kind)[i] == kFluid;
    MPI_Allreduce(&fluid_here, &fluid_total, 1, MPI_INT64_T, MPI_SUM, PETSC_COMM_WORLD);
    MPI_Allreduce(&fluid_here, &fluid_most, 1, MPI_INT64_T, MPI_MAX, PETSC_COMM_WORLD);
    ASSERT_EQ(fluid_total, 400);
    const double fluid_imbalance = 2.0 * fluid_most / fluid_total;
    const double all_imbalance = s.migrationStats().imbalance;
    if (balance) {
      // METIS's default tolerance is 3 %; the cells (3 dx a side, 9 particles) are the granularity
      EXPECT_LE(fluid_imbalance, 1.1);
      EXPECT_NEAR(s.migrationStats().class_imbalance, fluid_imbalance, 1e-12);
      EXPECT_LE(all_imbalance, 1.1);
      EXPECT_GE(all_imbalance, fluid_imbalance - 1e-12);
    } else {
      EXPECT_GE(fluid_imbalance, 1.9); // the fluid, a quarter of the particles, lies on one rank
      EXPECT_LE(all_imbalance, 1.1);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Dimensions, Decomposition, ::testing::Values(2, 3));
