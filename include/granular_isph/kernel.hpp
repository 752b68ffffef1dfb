#pragma once
// Smoothing kernels W(r, h) in 2D and 3D, with compact support kappa h.
//
// Wendland C2 (Wendland 1995, doi 10.1007/BF02123482): W = a_d (1 - q/2)^4 (2q + 1), q = r/h, q < 2,
// a_2 = 7/(4 pi h^2), a_3 = 21/(16 pi h^3). Cubic B-spline (Monaghan & Lattanzio 1985): a_d {1 - 1.5q^2 +
// 0.75q^3 (q < 1); 0.25(2 - q)^3 (q < 2)}, a_2 = 10/(7 pi h^2), a_3 = 1/(pi h^3).
// With -kernel_support kappa != 2 the kernel shape is stretched so its support is kappa h and it still
// integrates to 1 (equivalently: the standard kernel with smoothing length kappa h / 2).
#include "granular_isph/config.hpp"

#include <cmath>
#include <cstddef>

namespace granular_isph {

class Kernel {
public:
  Kernel(KernelType type, int dim, double h, double support_over_h);

  double support() const { return support_; }
  double h() const { return h_; }
  int dim() const { return dim_; }
  // W(r). Inline: the neighbour search calls both per pair, and as out-of-line calls they were about
  // a quarter of its time.
  double value(double r) const {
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
  // (1/r) dW/dr (<= 0), so grad_i W_ij = gradientFactor(r_ij) * (x_i - x_j); finite at r -> 0.
  double gradientFactor(double r) const {
    const double q = r / h_eff_;
    if (q >= 2.0) return 0.0;
    const double inv_h2 = inv_h2_;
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

  // value(r) and gradientFactor(r) together, bit for bit the same: the neighbour search needs both
  // for every pair, and they share q, t and the branches.
  void valueAndGradientFactor(double r, double *w, double *f) const {
    const double q = r / h_eff_;
    if (q >= 2.0) {
      *w = *f = 0.0;
      return;
    }
    if (type_ == KernelType::WendlandC2) {
      const double t = 1.0 - 0.5 * q;
      *w = alpha_ * t * t * t * t * (2.0 * q + 1.0);
      *f = -5.0 * alpha_ * t * t * t * inv_h2_;
      return;
    }
    *w = value(r);
    *f = gradientFactor(r);
  }

  // w[k] = W(r_k) and f[k] = F(r_k) for n squared distances r2[k] inside the support: the same bits as
  // valueAndGradientFactor, in a loop without branches for Wendland C2, so that it vectorises.
  void valuesAndGradientFactors(std::size_t n, const double *r2, double *w, double *f) const {
    if (type_ != KernelType::WendlandC2) {
      for (std::size_t k = 0; k < n; ++k) valueAndGradientFactor(std::sqrt(r2[k]), &w[k], &f[k]);
      return;
    }
    wendlandC2ValuesAndGradientFactors(n, r2, alpha_, h_eff_, inv_h2_, w, f);
  }

private:
  // valuesAndGradientFactors' Wendland C2 loop (kernel.cpp: compiled also for AVX2 and chosen at run time)
  static void wendlandC2ValuesAndGradientFactors(std::size_t n, const double *r2, double alpha, double h_eff,
                                                 double inv_h2, double *w, double *f);

  KernelType type_;
  int dim_;
  double h_, support_;
  double h_eff_;  // standard kernel's smoothing length (support = 2 h_eff)
  double alpha_;  // normalisation a_d
  double inv_h2_; // 1 / h_eff^2
};

} // namespace granular_isph
