#pragma once
// Smoothing kernels W(r, h) in 2D and 3D, with compact support kappa h.
//
// Wendland C2 (Wendland 1995, doi 10.1007/BF02123482): W = a_d (1 - q/2)^4 (2q + 1), q = r/h, q < 2,
// a_2 = 7/(4 pi h^2), a_3 = 21/(16 pi h^3). Cubic B-spline (Monaghan & Lattanzio 1985): a_d {1 - 1.5q^2 +
// 0.75q^3 (q < 1); 0.25(2 - q)^3 (q < 2)}, a_2 = 10/(7 pi h^2), a_3 = 1/(pi h^3).
// With -kernel_support kappa != 2 the kernel shape is stretched so its support is kappa h and it still
// integrates to 1 (equivalently: the standard kernel with smoothing length kappa h / 2).
#include "granular_isph/config.hpp"

namespace granular_isph {

class Kernel {
public:
  Kernel(KernelType type, int dim, double h, double support_over_h);

  double support() const { return support_; }
  double h() const { return h_; }
  int dim() const { return dim_; }
  // W(r)
  double value(double r) const;
  // (1/r) dW/dr (<= 0), so grad_i W_ij = gradientFactor(r_ij) * (x_i - x_j); finite at r -> 0.
  double gradientFactor(double r) const;

private:
  KernelType type_;
  int dim_;
  double h_, support_;
  double h_eff_; // standard kernel's smoothing length (support = 2 h_eff)
  double alpha_; // normalisation a_d
};

} // namespace granular_isph
