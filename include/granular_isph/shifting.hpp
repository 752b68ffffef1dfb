#pragma once
// Particle shifting (Lind, Xu, Stansby & Rogers 2012, doi 10.1016/j.jcp.2011.10.027; diffusion
// coefficient of Skillen et al. 2013, doi 10.1016/j.cma.2013.05.017):
//   dr_i = -D grad C_i,  grad C_i = sum_j V_j [1 + R (W_ij / W(dx))^4] grad_i W_ij,  D = A h |v_i| dt,
// R = 0.2, |dr_i| capped at -shifting_max dx. Wall particles count in grad C (nothing is shifted into
// a wall). Free surface (Lind et al. 2012, section 3.3): a surface particle shifts only along its
// surface, (I - n n) grad C with its outward normal n; a particle within one support of the surface
// uses the normal of its nearest surface particle. grad C there is dominated by the missing
// neighbours: its normal part would pull the interior to the surface, while the tangential part keeps
// the particles near a front from clustering (without it, two layers merged at the tip of a dam-break
// front and the run diverged at t = 0.1 s).
#include "granular_isph/isph_context.hpp"

#include <limits>

namespace granular_isph {

// The pair sums of one fluid particle's shift: grad C and its nearest free-surface neighbour. They
// depend on the positions and the surface flags only, so the first pass over the particle's pairs
// after the free-surface search gathers them (correctVelocity's), not a pass of their own (which was
// 4 % of a step at 400k particles).
struct ShiftSums {
  double grad_c[3] = {0.0, 0.0, 0.0};
  double nearest_r2 = std::numeric_limits<double>::max();
  std::int64_t nearest = -1; // the nearest surface neighbour of a particle not on the surface
};

// Adds one pair to a particle's ShiftSums.
class ShiftPairs {
public:
  explicit ShiftPairs(const IsphContext &ctx);
  // pair e (neighbour j, x_ij and its squared length) of a particle, `interior`: not on the surface
  void add(ShiftSums *sums, bool interior, std::int64_t e, std::size_t j, const double *xij,
           double r2) const {
    if (interior && kind_[j] == kFluid && surface_[j] > 0.5 && r2 < sums->nearest_r2) {
      sums->nearest_r2 = r2;
      sums->nearest = static_cast<std::int64_t>(j);
    }
    const double ratio = W_[e] / w_dx_;
    const double weight = V_ * (1.0 + kR * ratio * ratio * ratio * ratio) * F_[e];
    for (int a = 0; a < 3; ++a) sums->grad_c[a] += weight * xij[a];
  }

private:
  static constexpr double kR = 0.2;
  const double *W_, *F_, *surface_;
  const std::int64_t *kind_;
  double w_dx_, V_;
};

// The shift of every owned particle (3 per particle; zero for walls), from the pair sums of the fluid
// particles (in ctx.fluid's order) on the pair list of x^n.
void shiftParticles(const IsphContext &ctx, double dt, const std::vector<ShiftSums> &sums,
                    std::vector<double> *shift);

} // namespace granular_isph
