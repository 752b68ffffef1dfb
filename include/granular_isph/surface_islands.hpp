#pragma once
// Well-posedness of the PPE with a free surface: every group of fluid particles connected through
// their supports needs at least one Dirichlet (free-surface) particle, or its rows form a singular
// pure-Neumann block. Such groups arise where a few particles are jammed against walls: the walls
// count in their summation density, so none of them is flagged (docs/theory.md 9.4). The local part
// of the search; the exchange of the ghosts' marks between rounds is the caller's.
#include "granular_isph/neighbors.hpp"

#include <cstddef>
#include <cstdint>

namespace granular_isph {

// One round of the search over the owned particles: a fluid particle is anchored if it is flagged
// (surface[i] > 0.5) or linked through fluid neighbours (owned, or ghosts whose mark is current) to an
// anchored one. A pair links when -pairs.f >= min_link (the kernel's -(1/r) dW/dr falls with r, so
// this is a pair closer than the r where it equals min_link; 0: every pair). A weak link, a neighbour
// at the edge of the support, does not anchor: the PPE row of a particle held only by such pairs
// (and walls, Neumann) has a diagonal of 1e-4 of a full support's, and its pressure, the row's source
// over that diagonal, threw its neighbour at the flume impact (docs/theory.md 9.4). anchored[]
// (owned + ghosts, 1.0 = anchored) is updated in place for the owned particles; returns how many
// became anchored in this round.
std::size_t propagateAnchors(const NeighborList &pairs, const std::int64_t *kind, const double *surface,
                             std::size_t num_owned, double min_link, double *anchored);

// Flags (surface[i] = 1) every owned fluid particle that is not anchored; returns how many.
std::size_t flagUnanchored(const std::int64_t *kind, std::size_t num_owned, const double *anchored,
                           double *surface);

} // namespace granular_isph
