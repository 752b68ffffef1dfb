#pragma once
// The pair list of one step: for every owned particle i, its neighbours j (owned or ghost) with
// j != i and |x_i - x_j| < support (1 - 1e-10), in compressed rows (CSR). Built once per step from a local
// cell list and reused by every operator; the kernel value W_ij and factor F_ij = (1/r) dW/dr are cached, so
// grad_i W_ij = F_ij (x_i - x_j). Rows are owned particles, columns local indices (owned + ghosts).
#include "granular_isph/cell_grid.hpp"
#include "granular_isph/kernel.hpp"
#include "granular_isph/particles.hpp"

#include <cstdint>
#include <functional>
#include <vector>

namespace granular_isph {

struct NeighborList {
  std::vector<std::int64_t> offsets; // numOwned + 1
  std::vector<int> j;                // neighbour's local index
  std::vector<double> w;             // W_ij
  std::vector<double> f;             // (1/r) dW/dr at r_ij

  std::size_t numRows() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  std::int64_t begin(std::size_t i) const { return offsets[i]; }
  std::int64_t end(std::size_t i) const { return offsets[i + 1]; }
  std::int64_t count(std::size_t i) const { return offsets[i + 1] - offsets[i]; }
  std::size_t numPairs() const { return j.size(); }
};

// Builds the list over the owned + ghost particles of `store` (positions: 3 per particle).
void buildNeighborList(const ParticleStore &store, int position, const Kernel &kernel, NeighborList *list);
// The same on the cells of `grid` (edge >= support; ghosts at most one support outside it): where the
// owned particles are sorted by these cells (Domain::migrate), each particle's owned neighbours come
// out in ascending index order.
void buildNeighborList(const ParticleStore &store, int position, const Kernel &kernel, const CellGrid *grid,
                       NeighborList *list);
// The same, calling rows_done(first, end) as soon as the rows of owned particles [first, end) are
// complete (every few particles, in order, all of them once): a sum over each particle's pairs made
// there reads them while they are in cache.
// searched (per local particle, may be null = every particle): an owned particle not searched gets no
// pairs (count 0); the others get all theirs, not searched ones among them. After the first search the
// walls of an ISPH scene are not searched: only their own density and pressure, outputs, would read
// their rows, and those come from the fluid's side (wall_fields.hpp).
void buildNeighborList(const ParticleStore &store, int position, const Kernel &kernel, const CellGrid *grid,
                       NeighborList *list, const std::function<void(std::size_t, std::size_t)> &rows_done,
                       const char *searched = nullptr);

} // namespace granular_isph
