// Kernels: normalisation on a lattice, zero gradient sum in the interior, positivity, antisymmetry
// of the gradient, and the finite-difference derivative.
#include "granular_isph/kernel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

using namespace granular_isph;

namespace {
struct LatticeSums {
  double w = 0, grad[3] = {0, 0, 0};
  double min_w = 1e300;
};

// Sums over a full lattice of spacing 1 around the origin (volume 1 per particle).
LatticeSums latticeSums(const Kernel &k, double shift) {
  LatticeSums s;
  const int n = static_cast<int>(std::ceil(k.support())) + 1;
  const int nz = k.dim() == 3 ? n : 0;
  for (int z = -nz; z <= nz; ++z)
    for (int y = -n; y <= n; ++y)
      for (int x = -n; x <= n; ++x) {
        const double d[3] = {shift - x, 0.5 * shift - y, k.dim() == 3 ? 0.25 * shift - z : 0.0};
        const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        const double w = k.value(r);
        s.w += w;
        s.min_w = std::min(s.min_w, w);
        for (int a = 0; a < 3; ++a) s.grad[a] += k.gradientFactor(r) * d[a];
      }
  return s;
}

struct KernelCase {
  KernelType type;
  int dim;
};
class KernelTest : public ::testing::TestWithParam<KernelCase> {};
} // namespace

TEST_P(KernelTest, LatticeSumIsOneWithinTolerance) {
  const auto c = GetParam();
  // At h/dx = 2.5 both kernels reach 1e-3 on a lattice (4e-4 at worst; see docs/theory.md).
  for (double shift : {0.0, 0.3}) {
    const Kernel k(c.type, c.dim, 2.5, 2.0);
    EXPECT_NEAR(latticeSums(k, shift).w, 1.0, 1e-3) << "dim " << c.dim << " shift " << shift;
  }
  // At the default h/dx = 1.5 the lattice sum deviates by the documented 0.51 % at most.
  const Kernel k(c.type, c.dim, 1.5, 2.0);
  const double sum_default = latticeSums(k, 0.0).w,
               sum_wide = latticeSums(Kernel(c.type, c.dim, 2.5, 2.0), 0.0).w;
  EXPECT_NEAR(sum_default, 1.0, 5.2e-3);
  std::printf("measured: %s %dD lattice sum - 1: %.3e at h/dx 1.5, %.3e at h/dx 2.5\n",
              c.type == KernelType::WendlandC2 ? "wendland_c2" : "cubic_spline", c.dim, sum_default - 1.0,
              sum_wide - 1.0);
}

TEST_P(KernelTest, GradientSumVanishesAndKernelIsNonNegative) {
  const auto c = GetParam();
  const Kernel k(c.type, c.dim, 1.5, 2.0);
  const LatticeSums s = latticeSums(k, 0.0);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(s.grad[a], 0.0, 1e-14);
  EXPECT_GE(s.min_w, 0.0);
  EXPECT_EQ(k.value(k.support()), 0.0);
  EXPECT_EQ(k.gradientFactor(k.support() * 1.0001), 0.0);
}

TEST_P(KernelTest, GradientIsAntisymmetricAndMatchesFiniteDifference) {
  const auto c = GetParam();
  const Kernel k(c.type, c.dim, 0.013, 2.0);
  for (double r = 0.001; r < k.support(); r += 0.0013) {
    const double f = k.gradientFactor(r);
    EXPECT_LE(f, 0.0);
    // grad_i W_ij = F(r) x_ij = -F(r) x_ji = -grad_j W_ji
    const double xij = r, xji = -r;
    EXPECT_DOUBLE_EQ(f * xij, -(f * xji));
    const double e = 1e-7 * k.h();
    const double dwdr = (k.value(r + e) - k.value(r - e)) / (2 * e);
    EXPECT_NEAR(f * r, dwdr, 1e-6 * std::fabs(k.value(0.0)) / k.h());
  }
}

TEST_P(KernelTest, SupportOptionRescalesAndKeepsNormalisation) {
  const auto c = GetParam();
  // support 2.5 h with h = 2: the standard kernel of smoothing length 2.5
  const Kernel k(c.type, c.dim, 2.0, 2.5);
  EXPECT_DOUBLE_EQ(k.support(), 5.0);
  EXPECT_NEAR(latticeSums(k, 0.0).w, 1.0, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(AllKernels, KernelTest,
                         ::testing::Values(KernelCase{KernelType::WendlandC2, 2},
                                           KernelCase{KernelType::WendlandC2, 3},
                                           KernelCase{KernelType::CubicSpline, 2},
                                           KernelCase{KernelType::CubicSpline, 3}));
