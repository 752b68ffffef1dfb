// The pair list on the domain's cells and the row sort it makes cheap: with the owned particles
// sorted by the domain's cells (as Domain::migrate leaves them) every particle's neighbours come out
// in ascending index order and are the same pairs as on the plain local grid; RowBuffer::endRow
// gives the same sorted, merged row whichever of its two sorts it takes; the row cuts found by stepping
// from a hint are std::lower_bound's and std::upper_bound's, and orderByCell's storage order is
// std::sort's.
#include "granular_isph/cell_grid.hpp"
#include "granular_isph/linear_system.hpp"
#include "granular_isph/neighbor_keep.hpp"
#include "granular_isph/neighbors.hpp"
#include "granular_isph/sorted_search.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <random>

using namespace granular_isph;

namespace {
// The points into `store` (its core fields registered as f) in the storage order of Domain::migrate:
// by cell of `grid`, then by x, then by a stable key (here the points' own order).
void storeInCellOrder(const CellGrid &grid, const std::vector<std::array<double, 3>> &points,
                      const CoreFields &f, ParticleStore *store) {
  std::vector<std::size_t> order(points.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const std::int64_t ca = grid.cellOf(points[a].data()), cb = grid.cellOf(points[b].data());
    return ca != cb ? ca < cb : points[a][0] < points[b][0];
  });
  store->resize(points.size(), 0);
  double *pos = store->real(f.position);
  for (std::size_t k = 0; k < order.size(); ++k)
    for (int a = 0; a < 3; ++a) pos[3 * k + a] = points[order[k]][a];
}
} // namespace

TEST(NeighborList, OnDomainCellsAscendingAndSamePairsAsThePlainGrid) {
  const int dim = 3, n = 10;
  const double dx = 0.01;
  const Kernel kernel(KernelType::WendlandC2, dim, 1.5 * dx, 2.0);
  const CellGrid grid(dim, {0, 0, 0}, {n * dx, n * dx, n * dx}, {false, false, false}, kernel.support());
  ASSERT_GE(grid.edge()[0], kernel.support());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.3 * dx, 0.3 * dx);
  std::vector<std::array<double, 3>> points;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        points.push_back({(x + 0.5) * dx + u(rng), (y + 0.5) * dx + u(rng), (z + 0.5) * dx + u(rng)});
  ParticleStore store;
  const CoreFields f = registerCoreFields(&store);
  storeInCellOrder(grid, points, f, &store);
  NeighborList plain, on_grid;
  buildNeighborList(store, f.position, kernel, &plain);
  buildNeighborList(store, f.position, kernel, &grid, &on_grid);
  ASSERT_EQ(plain.numPairs(), on_grid.numPairs());
  std::size_t unsorted_rows = 0;
  for (std::size_t i = 0; i < store.numOwned(); ++i) {
    std::map<int, std::pair<double, double>> a, b;
    for (auto k = plain.begin(i); k < plain.end(i); ++k) a[plain.j[k]] = {plain.w[k], plain.f[k]};
    for (auto k = on_grid.begin(i); k < on_grid.end(i); ++k) {
      b[on_grid.j[k]] = {on_grid.w[k], on_grid.f[k]};
      if (k > on_grid.begin(i) && on_grid.j[k - 1] >= on_grid.j[k]) ++unsorted_rows;
    }
    ASSERT_EQ(a, b) << "particle " << i;
  }
  EXPECT_EQ(unsorted_rows, 0u);
}

// With rows to search (buildNeighborList's last argument): the searched particles keep the whole
// search's pairs, in the same order with the same values (the others among them), and the others get
// none. Here the searched particles are a block in one corner of a lattice (the fluid of a dam break,
// the rest its walls).
TEST(NeighborList, SearchedRowsKeepTheWholeSearchsPairsAndTheOthersHaveNone) {
  const int dim = 3, n = 12;
  const double dx = 0.01;
  const Kernel kernel(KernelType::WendlandC2, dim, 1.5 * dx, 2.0);
  const CellGrid grid(dim, {0, 0, 0}, {n * dx, n * dx, n * dx}, {false, false, false}, kernel.support());
  std::vector<std::array<double, 3>> points;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) points.push_back({(x + 0.5) * dx, (y + 0.5) * dx, (z + 0.5) * dx});
  ParticleStore store;
  const CoreFields f = registerCoreFields(&store);
  storeInCellOrder(grid, points, f, &store);
  const double *pos = store.real(f.position);
  std::vector<char> searched(points.size());
  for (std::size_t k = 0; k < points.size(); ++k)
    searched[k] = pos[3 * k] < 3 * dx && pos[3 * k + 1] < 3 * dx && pos[3 * k + 2] < 6 * dx;
  NeighborList whole, some;
  auto none = [](std::size_t, std::size_t) {};
  buildNeighborList(store, f.position, kernel, &grid, &whole, none);
  buildNeighborList(store, f.position, kernel, &grid, &some, none, searched.data());
  std::size_t kept = 0, unsearched_neighbours = 0;
  for (std::size_t i = 0; i < store.numOwned(); ++i) {
    if (!searched[i]) {
      EXPECT_EQ(some.count(i), 0) << "particle " << i;
      continue;
    }
    ++kept;
    ASSERT_EQ(some.count(i), whole.count(i)) << "particle " << i;
    for (auto e = 0; e < whole.count(i); ++e) {
      ASSERT_EQ(some.j[some.begin(i) + e], whole.j[whole.begin(i) + e]);
      ASSERT_EQ(some.w[some.begin(i) + e], whole.w[whole.begin(i) + e]);
      ASSERT_EQ(some.f[some.begin(i) + e], whole.f[whole.begin(i) + e]);
      unsearched_neighbours += !searched[static_cast<std::size_t>(whole.j[whole.begin(i) + e])];
    }
  }
  EXPECT_EQ(kept, 3u * 3u * 6u);
  EXPECT_GT(unsearched_neighbours, 0u); // the block's rows hold pairs with the unsearched particles
}

namespace {
// endRow's result for the given row, as (column, value) pairs
std::vector<std::pair<PetscInt, PetscScalar>> closeRow(const std::vector<PetscInt> &cols,
                                                       const std::vector<PetscScalar> &vals) {
  RowBuffer rows;
  for (std::size_t e = 0; e < cols.size(); ++e) rows.add(cols[e], vals[e]);
  rows.endRow();
  std::vector<PetscInt> out_cols;
  std::vector<PetscScalar> out_vals;
  rows.row(0, &out_cols, &out_vals);
  std::vector<std::pair<PetscInt, PetscScalar>> out;
  for (std::size_t e = 0; e < out_cols.size(); ++e) out.emplace_back(out_cols[e], out_vals[e]);
  return out;
}
} // namespace

TEST(RowBuffer, NearlySortedAndShuffledRowsCloseToTheSameSortedMergedRow) {
  // ascending neighbour columns, two ghost columns out of place, a repeated column (periodic images)
  // and the diagonal last: the insertion-sort path
  const std::vector<PetscInt> near_cols = {3, 5, 9, 400, 12, 17, 17, 20, 2, 11};
  std::vector<PetscScalar> vals(near_cols.size());
  for (std::size_t e = 0; e < vals.size(); ++e) vals[e] = 0.1 * static_cast<double>(e + 1);
  const auto near = closeRow(near_cols, vals);
  const std::vector<std::pair<PetscInt, PetscScalar>> expected = {
      {2, 0.9}, {3, 0.1}, {5, 0.2}, {9, 0.3}, {11, 1.0}, {12, 0.5}, {17, 0.6 + 0.7}, {20, 0.8}, {400, 0.4}};
  ASSERT_EQ(near.size(), expected.size());
  for (std::size_t e = 0; e < near.size(); ++e) {
    EXPECT_EQ(near[e].first, expected[e].first);
    EXPECT_DOUBLE_EQ(near[e].second, expected[e].second);
  }
  // a long shuffled row (more descents than the insertion sort takes): std::sort, same result
  std::vector<PetscInt> cols(200);
  std::iota(cols.begin(), cols.end(), 0);
  cols.push_back(50); // repeated
  std::mt19937 rng(3);
  std::shuffle(cols.begin(), cols.end(), rng);
  std::vector<PetscScalar> v(cols.size());
  for (std::size_t e = 0; e < v.size(); ++e) v[e] = static_cast<double>(cols[e]) + 0.5;
  const auto shuffled = closeRow(cols, v);
  ASSERT_EQ(shuffled.size(), 200u);
  for (std::size_t e = 0; e < shuffled.size(); ++e) {
    EXPECT_EQ(shuffled[e].first, static_cast<PetscInt>(e));
    EXPECT_DOUBLE_EQ(shuffled[e].second, (e == 50 ? 2.0 : 1.0) * (static_cast<double>(e) + 0.5));
  }
}

TEST(NeighborList, KeepLoopAvx512SameAsScalar) {
  if (!keepInsideAvx512Available()) GTEST_SKIP() << "no AVX-512 F + VL on this CPU";
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> r2(0.0, 2.0);
  for (std::size_t m : {0, 1, 7, 8, 9, 16, 23, 64, 101}) {
    std::vector<int> candidate(m);
    std::vector<double> q(m);
    std::iota(candidate.begin(), candidate.end(), 40);
    for (double &v : q) v = r2(rng);
    if (m > 3) q[3] = 1.0; // exactly at the support: out
    const std::size_t self = m > 5 ? 45 : 0, before = 3;
    std::vector<int> j_s(before + m + 8, -1), j_v(before + m + 8, -1);
    std::vector<double> r_s(before + m + 8, -1.0), r_v(before + m + 8, -1.0);
    const std::size_t n_s =
        keepInsideScalar(m, candidate.data(), q.data(), 1.0, self, before, j_s.data(), r_s.data());
    const std::size_t n_v =
        keepInsideAvx512(m, candidate.data(), q.data(), 1.0, self, before, j_v.data(), r_v.data());
    ASSERT_EQ(n_s, n_v) << "m = " << m;
    std::size_t expected = before;
    for (std::size_t k = 0; k < m; ++k)
      expected += q[k] < 1.0 && static_cast<std::size_t>(candidate[k]) != self;
    EXPECT_EQ(n_s, expected);
    for (std::size_t k = 0; k < n_s; ++k) {
      EXPECT_EQ(j_s[k], j_v[k]) << "m = " << m << ", entry " << k;
      EXPECT_EQ(r_s[k], r_v[k]) << "m = " << m << ", entry " << k;
    }
  }
}

// From every hint in the range, for values below, between, on (repeated ones too) and above the
// entries, and on sub-ranges: the same place as the standard searches.
TEST(SortedSearch, SteppingFromAnyHintGivesTheStandardBounds) {
  const std::vector<double> a = {0.1, 0.2, 0.2, 0.2, 0.5, 0.7, 0.7, 1.0, 1.3, 2.0};
  const std::vector<double> values = {-1.0, 0.1, 0.15, 0.2, 0.3, 0.7, 0.9, 1.3, 2.0, 5.0};
  const auto n = static_cast<std::int64_t>(a.size());
  int checked = 0;
  for (std::int64_t lo = 0; lo <= n; ++lo)
    for (std::int64_t hi = lo; hi <= n; ++hi)
      for (std::int64_t h = lo; h <= hi; ++h)
        for (double v : values) {
          const std::int64_t lower = std::lower_bound(a.data() + lo, a.data() + hi, v) - a.data();
          const std::int64_t upper = std::upper_bound(a.data() + lo, a.data() + hi, v) - a.data();
          ASSERT_EQ(lowerBoundFrom(a.data(), lo, hi, h, v), lower) << lo << " " << hi << " " << h << " " << v;
          ASSERT_EQ(upperBoundFrom(a.data(), lo, hi, h, v), upper) << lo << " " << hi << " " << h << " " << v;
          ++checked;
        }
  EXPECT_EQ(checked, 2860);
}

// The storage order: orderByCell gives std::sort's (cell, x, id) order, for indices that arrive nearly
// sorted (last step's order) and for shuffled ones, with repeated x in a cell (ties broken by id).
TEST(SortedSearch, OrderByCellIsTheSortByCellThenXThenId) {
  std::mt19937 rng(5);
  const std::int64_t ncells = 37;
  const std::size_t n = 2000;
  std::vector<std::int64_t> cell(n), ids(n);
  std::vector<double> x(3 * n, 0.0);
  std::uniform_int_distribution<std::int64_t> pick_cell(0, ncells - 1);
  std::uniform_int_distribution<int> pick_x(0, 40); // few values: many ties within a cell
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = pick_cell(rng);
    x[3 * i] = 0.01 * pick_x(rng);
    ids[i] = static_cast<std::int64_t>((i * 7919) % n);
  }
  auto reference = [&](std::vector<std::size_t> order) {
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      if (cell[a] != cell[b]) return cell[a] < cell[b];
      if (x[3 * a] != x[3 * b]) return x[3 * a] < x[3 * b];
      return ids[a] < ids[b];
    });
    return order;
  };
  std::vector<std::size_t> shuffled(n);
  std::iota(shuffled.begin(), shuffled.end(), 0);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  std::vector<std::size_t> nearly = reference(shuffled);
  std::swap(nearly[10], nearly[11]); // a few particles moved since the last sort
  std::swap(nearly[500], nearly[900]);
  nearly.resize(n - 3); // and three left the rank
  for (const std::vector<std::size_t> &order : {shuffled, nearly}) {
    std::vector<std::size_t> got = order;
    orderByCell(ncells, cell, x.data(), ids.data(), &got);
    EXPECT_EQ(got, reference(order));
  }
  // without ids (the neighbour search's use, int indices): ties in x keep the order given, and the
  // cells' runs start where the counts say
  std::vector<int> given(n), got(n);
  std::iota(given.begin(), given.end(), 0);
  std::shuffle(given.begin(), given.end(), rng);
  std::vector<int> stable = given;
  std::stable_sort(stable.begin(), stable.end(), [&](int a, int b) {
    const auto ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
    if (cell[ua] != cell[ub]) return cell[ua] < cell[ub];
    return x[3 * ua] < x[3 * ub];
  });
  got = given;
  std::vector<std::int64_t> start;
  orderByCell(ncells, cell, x.data(), nullptr, &got, &start);
  EXPECT_EQ(got, stable);
  ASSERT_EQ(start.size(), static_cast<std::size_t>(ncells) + 1);
  for (std::int64_t c = 0; c < ncells; ++c)
    EXPECT_EQ(start[c + 1] - start[c], std::count(cell.begin(), cell.end(), c));
}
