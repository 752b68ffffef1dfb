#include "granular_isph/kernel.hpp"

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

} // namespace granular_isph
