#pragma once
// Particle shifting (Lind, Xu, Stansby & Rogers 2012, doi 10.1016/j.jcp.2011.10.027; diffusion
// coefficient of Skillen et al. 2013, doi 10.1016/j.cma.2013.05.017):
//   dr_i = -D grad C_i,  grad C_i = sum_j V_j [1 + R (W_ij / W(dx))^4] grad_i W_ij,  D = A h |v_i| dt,
// R = 0.2, |dr_i| capped at -shifting_max dx. Wall particles count in grad C (nothing is shifted into
// a wall). Free surface: a particle on the surface or within one support of it is not shifted
// (their grad C is dominated by the missing neighbours; shifting them would pull the interior to the
// surface).
#include "granular_isph/isph_context.hpp"

namespace granular_isph {

// The shift of every owned particle (3 per particle; zero for walls), from the pair list of x^n.
void shiftParticles(const IsphContext &ctx, double dt, std::vector<double> *shift);

} // namespace granular_isph
