#include "granular_isph/neighbors.hpp"

#include "granular_isph/neighbor_keep.hpp"
#include "granular_isph/simd_clones.hpp"
#include "granular_isph/sorted_search.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace granular_isph {

namespace {
// q[k] = |x_i - x_k|^2 over a contiguous run of candidates (ez = 0 in 2D: the sum is unchanged); compiled
// also for AVX2 (no FMA: the same bits) and chosen at run time, as the Wendland loop in kernel.cpp
GISPH_AVX2_CLONES void squaredDistances(std::size_t m, const double *X, const double *Y, const double *Z,
                                        double xi, double yi, double zi, double *q) {
  for (std::size_t k = 0; k < m; ++k) {
    const double ex = xi - X[k], ey = yi - Y[k], ez = zi - Z[k];
    q[k] = ex * ex + ey * ey + ez * ez;
  }
}
} // namespace

void buildNeighborList(const ParticleStore &store, int position, const Kernel &kernel, NeighborList *list) {
  buildNeighborList(store, position, kernel, nullptr, list);
}

void buildNeighborList(const ParticleStore &store, int position, const Kernel &kernel, const CellGrid *grid,
                       NeighborList *list) {
  buildNeighborList(store, position, kernel, grid, list, [](std::size_t, std::size_t) {});
}

void buildNeighborList(const ParticleStore &store, int position, const Kernel &kernel, const CellGrid *grid,
                       NeighborList *list, const std::function<void(std::size_t, std::size_t)> &rows_done,
                       const char *searched) {
  const int d = kernel.dim();
  // Pairs at the support radius carry W = grad W = 0; cutting slightly inside it makes lattice pairs
  // at exactly the support (common at h/dx = 1.5) independent of the rounding of periodic shifts.
  const double support = kernel.support(), support2 = support * support * (1.0 - 1e-10);
  const std::size_t nlocal = store.numLocal(), nowned = store.numOwned();
  const double *x = store.real(position);
  list->offsets.assign(nowned + 1, 0);
  list->j.clear();
  list->w.clear();
  list->f.clear();
  if (nlocal == 0) return;
  // 1. a dense local cell grid over the cells of the local particles: the cells of `grid` (the
  // domain's, by whose cells the owned particles are sorted), or cells of edge = support from the
  // lowest local position
  std::vector<std::array<int, 3>> coords(nlocal);
  double lo[3] = {0, 0, 0};
  if (!grid)
    for (int a = 0; a < d; ++a) {
      lo[a] = std::numeric_limits<double>::max();
      for (std::size_t i = 0; i < nlocal; ++i) lo[a] = std::min(lo[a], x[3 * i + a]);
    }
  int cmin[3] = {0, 0, 0}, n[3] = {1, 1, 1};
  {
    int cmax[3] = {0, 0, 0};
    for (int a = 0; a < 3; ++a) {
      cmin[a] = std::numeric_limits<int>::max();
      cmax[a] = std::numeric_limits<int>::lowest();
    }
    for (std::size_t i = 0; i < nlocal; ++i) {
      std::array<int, 3> &c = coords[i];
      if (grid) {
        c = grid->coordsOf(&x[3 * i]);
      } else {
        c = {0, 0, 0};
        for (int a = 0; a < d; ++a) c[a] = static_cast<int>((x[3 * i + a] - lo[a]) / support);
      }
      for (int a = 0; a < 3; ++a) {
        cmin[a] = std::min(cmin[a], c[a]);
        cmax[a] = std::max(cmax[a], c[a]);
      }
    }
    for (int a = 0; a < 3; ++a) n[a] = cmax[a] - cmin[a] + 1;
  }
  // Cells in lexicographic order (x fastest), particles of a cell in x order (then index order): a row
  // of cells x - 1 .. x + 1 is then one range sorted by x, which a binary search cuts to the support.
  // With the owned particles sorted by the domain's cells and x (Domain::migrate), every particle's
  // owned neighbours come out in ascending index order, and so do the matrix columns built from them.
  auto cellOf = [&](std::size_t i) {
    const std::array<int, 3> &c = coords[i];
    return (static_cast<std::int64_t>(c[2] - cmin[2]) * n[1] + (c[1] - cmin[1])) * n[0] + (c[0] - cmin[0]);
  };
  const std::int64_t ncells = static_cast<std::int64_t>(n[0]) * n[1] * n[2];
  std::vector<std::int64_t> cell(nlocal);
  for (std::size_t i = 0; i < nlocal; ++i) cell[i] = cellOf(i);
  // by cell, then by x within each cell (ties in index order): the owned particles arrive sorted and
  // only the ghosts (after them in index order) move
  std::vector<int> sorted(nlocal);
  std::iota(sorted.begin(), sorted.end(), 0);
  std::vector<std::int64_t> start;
  orderByCell(ncells, cell, x, nullptr, &sorted, &start);
  // positions in cell order, one array per axis: the distance test below runs over contiguous
  // candidate ranges and vectorises
  std::vector<double> xs[3];
  for (int a = 0; a < 3; ++a) {
    xs[a].resize(nlocal);
    for (std::size_t k = 0; k < nlocal; ++k)
      xs[a][k] = a < d ? x[3 * static_cast<std::size_t>(sorted[k]) + a] : 0.0;
  }
  std::vector<double> r2(64);
  // the pairs before they are appended: neighbours and squared distances, then W and F
  std::vector<int> hit_j(256);
  std::vector<double> hit_r2(256), hit_w, hit_f;
  // the cells' lower corner and edge, for the distance of a row of cells from a particle
  double base[3], edge[3];
  for (int a = 0; a < 3; ++a) {
    base[a] = grid ? grid->lo()[a] : lo[a];
    edge[a] = grid ? grid->edge()[a] : support;
  }
  // distance along axis a from coordinate v to the slab of absolute cell coordinate c (0 inside): a
  // lower bound for every particle binned there (the grid clamps ghosts outside it into its outer
  // cells, which only puts them farther)
  auto slabGap = [&](int a, int c, double v) {
    const double below = base[a] + c * edge[a] - v, above = v - (base[a] + (c + 1) * edge[a]);
    return std::max(0.0, std::max(below, above));
  };
  // 2. pairs of each owned particle: per row of cells (z, y), the cells x - 1 .. x + 1 are one
  // contiguous range of the particles, sorted by x. A row whose (y, z) distance d from the particle is
  // beyond the support is skipped, and the others are cut by binary search to |x - x_i| < sqrt(s^2 - d^2):
  // 0.46 of the candidates of the whole rows in 3D with cells of edge s (docs/theory.md 4), the same pairs.
  // Room for the typical pair count in all three arrays, only ever grown and then with slack: on
  // several ranks the owned count changes a little every step, and a new array is new pages to fault
  // in (at 10 us a page on these virtual machines). Reserved pages cost nothing until written; W and F
  // grown by doubling instead faulted in every generation of their arrays in the first step, twice
  // their size (docs/performance.md "Session 26").
  const std::size_t room = nowned * (d == 2 ? 30 : 110);
  for (auto *v : {&list->w, &list->f})
    if (v->capacity() < room) v->reserve(room + room / 8);
  if (list->j.capacity() < room) list->j.reserve(room + room / 8);
  static const bool vectorised = keepInsideAvx512Available();
  // The pairs of several particles are gathered before W and F are computed and the list appended:
  // per particle, those were four short calls (the kernel loop and three copies), whose overhead was
  // about as large as their work. The same values in the same order.
  constexpr std::size_t kBatchPairs = 1024;
  std::size_t hits = 0; // pairs gathered, not yet appended
  std::size_t done = 0; // owned particles whose rows rows_done has seen
  auto flush = [&] {
    hit_w.resize(std::max(hit_w.size(), hits));
    hit_f.resize(std::max(hit_f.size(), hits));
    kernel.valuesAndGradientFactors(hits, hit_r2.data(), hit_w.data(), hit_f.data());
    list->j.insert(list->j.end(), hit_j.begin(), hit_j.begin() + static_cast<std::ptrdiff_t>(hits));
    list->w.insert(list->w.end(), hit_w.begin(), hit_w.begin() + static_cast<std::ptrdiff_t>(hits));
    list->f.insert(list->f.end(), hit_f.begin(), hit_f.begin() + static_cast<std::ptrdiff_t>(hits));
    hits = 0;
  };
  // The particles of a cell come one after the other, sorted by x, and search the same nine rows, so a
  // row's cut moves only a few places from one particle to the next: it is found by stepping from the
  // last particle's (the same positions as std::lower_bound / upper_bound, with one mispredicted branch
  // instead of one per halving of the range).
  std::int64_t hint_begin[9] = {}, hint_end[9] = {};
  std::int64_t hint_cell = -1;
  for (std::size_t i = 0; i < nowned; ++i) {
    const std::int64_t ci = cell[i];
    const bool hinted = ci == hint_cell;
    hint_cell = ci;
    const int cx = static_cast<int>(ci % n[0]), cy = static_cast<int>((ci / n[0]) % n[1]),
              cz = static_cast<int>(ci / (static_cast<std::int64_t>(n[0]) * n[1]));
    if (searched && !searched[i]) {
      list->offsets[i + 1] = static_cast<std::int64_t>(list->j.size() + hits);
      continue;
    }
    const double xi = x[3 * i], yi = x[3 * i + 1], zi = d == 3 ? x[3 * i + 2] : 0.0;
    const int x0 = std::max(0, cx - 1), x1 = std::min(n[0] - 1, cx + 1);
    for (int z = std::max(0, cz - 1); z <= std::min(n[2] - 1, cz + 1); ++z)
      for (int y = std::max(0, cy - 1); y <= std::min(n[1] - 1, cy + 1); ++y) {
        const std::int64_t row = (static_cast<std::int64_t>(z) * n[1] + y) * n[0];
        const double gy = y == cy ? 0.0 : slabGap(1, y + cmin[1], yi);
        const double gz = z == cz || d == 2 ? 0.0 : slabGap(2, z + cmin[2], zi);
        const double chord2 = support2 - gy * gy - gz * gz;
        if (chord2 <= 0) continue;
        const double chord = std::sqrt(chord2);
        const double *row_x = xs[0].data();
        const std::int64_t first = start[row + x0], last = start[row + x1 + 1];
        const int t = 3 * (z - cz + 1) + (y - cy + 1);
        std::int64_t begin, end;
        if (hinted) {
          // (a row the last particle skipped keeps an older hint: any start in the range gives the cut)
          begin = lowerBoundFrom(row_x, first, last, std::clamp(hint_begin[t], first, last), xi - chord);
          end = upperBoundFrom(row_x, begin, last, std::clamp(hint_end[t], begin, last), xi + chord);
        } else {
          begin = std::lower_bound(row_x + first, row_x + last, xi - chord) - row_x;
          end = std::upper_bound(row_x + begin, row_x + last, xi + chord) - row_x;
        }
        hint_begin[t] = begin;
        hint_end[t] = end;
        const std::size_t m = static_cast<std::size_t>(end - begin);
        if (r2.size() < m) r2.resize(2 * m);
        if (hit_j.size() < hits + m + 8) {
          hit_j.resize(2 * (hits + m + 8));
          hit_r2.resize(2 * (hits + m + 8));
        }
        const double *X = &xs[0][begin], *Y = &xs[1][begin], *Z = &xs[2][begin];
        double *q = r2.data();
        squaredDistances(m, X, Y, Z, xi, yi, zi, q);
        hits = vectorised
                   ? keepInsideAvx512(m, &sorted[begin], q, support2, i, hits, hit_j.data(), hit_r2.data())
                   : keepInsideScalar(m, &sorted[begin], q, support2, i, hits, hit_j.data(), hit_r2.data());
      }
    list->offsets[i + 1] = static_cast<std::int64_t>(list->j.size() + hits);
    if (hits >= kBatchPairs) {
      flush();
      rows_done(done, i + 1);
      done = i + 1;
    }
  }
  flush();
  rows_done(done, nowned);
}

} // namespace granular_isph
