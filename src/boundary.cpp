#include "granular_isph/boundary.hpp"

#include <algorithm>
#include <climits>
#include <cmath>

namespace granular_isph {

namespace {
// sum V W over the lattice points with x index >= x_first (-n: the whole lattice)
double latticeSum(const Kernel &kernel, double dx, int x_first) {
  const int n = static_cast<int>(std::ceil(kernel.support() / dx)) + 1;
  const int nz = kernel.dim() == 3 ? n : 0;
  double sum = 0.0;
  for (int z = -nz; z <= nz; ++z)
    for (int y = -n; y <= n; ++y)
      for (int x = std::max(x_first, -n); x <= n; ++x)
        sum += kernel.value(dx * std::sqrt(double(x * x + y * y + z * z)));
  return sum * std::pow(dx, kernel.dim());
}
} // namespace

double latticeKernelSum(const Kernel &kernel, double dx) {
  return latticeSum(kernel, dx, INT_MIN);
}

double latticeWallKernelSum(const Kernel &kernel, double dx) {
  return latticeSum(kernel, dx, 1);
}

double latticeLaplacianScale(const Kernel &kernel, double dx, double eta2) {
  const int n = static_cast<int>(std::ceil(kernel.support() / dx)) + 1;
  const int nz = kernel.dim() == 3 ? n : 0;
  const double volume = std::pow(dx, kernel.dim());
  double sum = 0.0;
  for (int z = -nz; z <= nz; ++z)
    for (int y = -n; y <= n; ++y)
      for (int x = -n; x <= n; ++x) {
        const double r2 = dx * dx * double(x * x + y * y + z * z);
        if (r2 == 0.0) continue;
        sum += -2.0 * volume * kernel.gradientFactor(std::sqrt(r2)) * r2 / (r2 + eta2) * r2;
      }
  return 2.0 * kernel.dim() / sum;
}

namespace {
// neighbours of a particle in a full lattice support (walls and fluid alike)
std::int64_t latticeNeighbourCount(const Config &c) {
  const int n = static_cast<int>(std::ceil(c.support() / c.dx));
  const int nz = c.dim == 3 ? n : 0;
  std::int64_t count = 0;
  for (int z = -nz; z <= nz; ++z)
    for (int y = -n; y <= n; ++y)
      for (int x = -n; x <= n; ++x) {
        const double r = c.dx * std::sqrt(double(x * x + y * y + z * z));
        count += r > 0 && r < c.support();
      }
  return count;
}
} // namespace

std::size_t detectFreeSurface(const Config &c, const NeighborList &pairs, const ParticleStore &store,
                              const CoreFields &f, double *flags) {
  const std::size_t n = store.numOwned();
  // Fewer than half the neighbours of a full support: a particle in the spray, whatever its density
  // says. Two almost coincident sprayed particles (0.03 dx apart, 3 neighbours each) had 0.91 rho0,
  // became PPE unknowns and formed a singular 2 x 2 block (the 45 deg flume, step 2680, docs/theory.md 9.4).
  const std::int64_t sparse = latticeNeighbourCount(c) / 2;
  const std::int64_t *kind = store.integer(f.kind);
  const double *rho = store.real(f.density);
  const double *x = store.real(f.position);
  const double volume = std::pow(c.dx, c.dim);
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    // Hysteresis: a particle flagged in the last step stays flagged up to threshold (1 + band). A
    // particle of a deposit at rest sat at 0.900 rho0, its flag flipped every step, its pressure jumped
    // between 0 and 34 Pa and kicked its neighbours by 1-4e-3 m/s (docs/theory.md 9.4).
    const double threshold =
        c.free_surface_threshold * (flags[i] > 0.5 ? 1.0 + c.free_surface_hysteresis : 1.0);
    flags[i] = 0.0;
    if (kind[i] != kFluid || c.free_surface_method == FreeSurfaceMethod::None) continue;
    bool surface = pairs.end(i) - pairs.begin(i) < sparse;
    if (!surface && c.free_surface_method == FreeSurfaceMethod::Density) {
      surface = rho[i] < threshold * c.rho;
    } else if (!surface) {
      double div_r = 0.0;
      for (auto k = pairs.begin(i); k < pairs.end(i); ++k) {
        const int j = pairs.j[k];
        double r2 = 0.0;
        for (int a = 0; a < 3; ++a) r2 += (x[3 * i + a] - x[3 * j + a]) * (x[3 * i + a] - x[3 * j + a]);
        div_r -= volume * pairs.f[k] * r2;
      }
      surface = div_r < threshold;
    }
    if (surface) {
      flags[i] = 1.0;
      ++count;
    }
  }
  return count;
}

} // namespace granular_isph
