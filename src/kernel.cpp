#include "granular_isph/kernel.hpp"

#include <cmath>

namespace granular_isph {

Kernel::Kernel(KernelType type, int dim, double h, double support_over_h)
    : type_(type), dim_(dim), h_(h), support_(support_over_h * h), h_eff_(0.5 * support_over_h * h) {
  const double pi = M_PI;
  const double hd = std::pow(h_eff_, dim);
  if (type_ == KernelType::WendlandC2)
    alpha_ = (dim == 2 ? 7.0 / (4.0 * pi) : 21.0 / (16.0 * pi)) / hd;
  else
    alpha_ = (dim == 2 ? 10.0 / (7.0 * pi) : 1.0 / pi) / hd;
}

double Kernel::value(double r) const {
  const double q = r / h_eff_;
  if (q >= 2.0) return 0.0;
  if (type_ == KernelType::WendlandC2) {
    const double t = 1.0 - 0.5 * q;
    return alpha_ * t * t * t * t * (2.0 * q + 1.0);
  }
  if (q < 1.0) return alpha_ * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
  const double t = 2.0 - q;
  return alpha_ * 0.25 * t * t * t;
}

double Kernel::gradientFactor(double r) const {
  const double q = r / h_eff_;
  if (q >= 2.0) return 0.0;
  const double inv_h2 = 1.0 / (h_eff_ * h_eff_);
  if (type_ == KernelType::WendlandC2) {
    // dW/dq = -5 q (1 - q/2)^3, so (1/r) dW/dr = -5 (1 - q/2)^3 / h^2.
    const double t = 1.0 - 0.5 * q;
    return -5.0 * alpha_ * t * t * t * inv_h2;
  }
  if (q < 1.0) return alpha_ * (-3.0 + 2.25 * q) * inv_h2;
  // dW/dq = -0.75 (2 - q)^2, divided by q; q >= 1 here so it is finite.
  const double t = 2.0 - q;
  return -0.75 * alpha_ * t * t / q * inv_h2;
}

} // namespace granular_isph
