#pragma once
// A wall particle's density and pressure (outputs: no operator of the step reads them) from its
// neighbours' side. After the first search the walls get no pairs of their own (neighbors.hpp), but the
// pairs a wall's row would hold are in its neighbours' rows: the search is symmetric (the same squared
// distance, the same W). So
//   rho_w = rho_dry,w + sum_{i not a wall} m_i W_iw / s           (s: the lattice kernel sum)
//   p_w   = sum_{i fluid} (p_i + rho0 g . (x_w - x_i)) W_iw / sum_{i fluid} W_iw   (0 without fluid)
// which is what the summation density and interpolateWallPressure give on a wall's own row, summed in
// another order (the same terms).
#include "granular_isph/config.hpp"
#include "granular_isph/neighbors.hpp"
#include "granular_isph/particles.hpp"

namespace granular_isph {

// Per local particle (owned and ghost) 3 sums into `sums` (zeroed here): sum m_i W_iw over the
// non-wall rows i next to wall w, and the numerator and denominator of p_w over the fluid rows. The
// ghosts' sums belong to their owners: the caller adds them there (a halo scatter-add) before
// finishWallFields.
void wallSumsFromNeighbours(const Config &c, const NeighborList &pairs, const ParticleStore &store,
                            const CoreFields &f, double *sums);

// Density and pressure of the owned walls from their sums; `dry`: each wall's density with walls alone
// in its support, `density_scale`: s above.
void finishWallFields(const ParticleStore &store, const CoreFields &f, const double *dry,
                      double density_scale, const double *sums, double *density, double *pressure);

} // namespace granular_isph
