#include "granular_isph/wall_fields.hpp"

#include <algorithm>

namespace granular_isph {

void wallSumsFromNeighbours(const Config &c, const NeighborList &pairs, const ParticleStore &store,
                            const CoreFields &f, double *sums) {
  const std::int64_t *kind = store.integer(f.kind);
  const double *x = store.real(f.position), *mass = store.real(f.mass), *pressure = store.real(f.pressure);
  std::fill(sums, sums + 3 * store.numLocal(), 0.0);
  for (std::size_t i = 0; i < store.numOwned(); ++i) {
    if (kind[i] == kWall) continue;
    const bool fluid = kind[i] == kFluid;
    for (auto e = pairs.begin(i); e < pairs.end(i); ++e) {
      const auto w = static_cast<std::size_t>(pairs.j[e]);
      if (kind[w] != kWall) continue;
      double *s = &sums[3 * w];
      s[0] += mass[i] * pairs.w[e];
      if (!fluid) continue;
      double g_x = 0.0; // g . (x_w - x_i), as interpolateWallPressure sums it
      for (int a = 0; a < 3; ++a) g_x += c.gravity[a] * (x[3 * w + a] - x[3 * i + a]);
      s[1] += (pressure[i] + c.rho * g_x) * pairs.w[e];
      s[2] += pairs.w[e];
    }
  }
}

void finishWallFields(const ParticleStore &store, const CoreFields &f, const double *dry,
                      double density_scale, const double *sums, double *density, double *pressure) {
  const std::int64_t *kind = store.integer(f.kind);
  for (std::size_t w = 0; w < store.numOwned(); ++w) {
    if (kind[w] != kWall) continue;
    const double *s = &sums[3 * w];
    density[w] = dry[w] + s[0] / density_scale;
    pressure[w] = s[2] > 0 ? s[1] / s[2] : 0.0;
  }
}

} // namespace granular_isph
