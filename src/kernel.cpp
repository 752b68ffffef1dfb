#include "granular_isph/kernel.hpp"
#include "granular_isph/simd_clones.hpp"

#include <cmath>

namespace granular_isph {

Kernel::Kernel(KernelType type, int dim, double h, double support_over_h)
    : type_(type), dim_(dim), h_(h), support_(support_over_h * h), h_eff_(0.5 * support_over_h * h) {
  inv_h2_ = 1.0 / (h_eff_ * h_eff_);
  const double pi = M_PI;
  const double hd = std::pow(h_eff_, dim);
  if (type_ == KernelType::WendlandC2)
    alpha_ = (dim == 2 ? 7.0 / (4.0 * pi) : 21.0 / (16.0 * pi)) / hd;
  else
    alpha_ = (dim == 2 ? 10.0 / (7.0 * pi) : 1.0 / pi) / hd;
}

// In a loop of its own so that it vectorises: with AVX2 (4 lanes; no FMA, so the same bits as the
// generic 2-lane loop) where the CPU has it. A clone for AVX-512 is left out: GCC 12 miscompiles some
// 512-bit code (docs/performance.md "AVX-512 at run time"), and on AMD Zen 4 its lanes are AVX2's twice.
GISPH_AVX2_CLONES void Kernel::wendlandC2ValuesAndGradientFactors(std::size_t n, const double *r2,
                                                                  double alpha, double h_eff, double inv_h2,
                                                                  double *w, double *f) {
  for (std::size_t k = 0; k < n; ++k) {
    const double q = std::sqrt(r2[k]) / h_eff;
    const double t = 1.0 - 0.5 * q;
    w[k] = alpha * t * t * t * t * (2.0 * q + 1.0);
    f[k] = -5.0 * alpha * t * t * t * inv_h2;
  }
}

} // namespace granular_isph
