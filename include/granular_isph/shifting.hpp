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

namespace granular_isph {

// The shift of every owned particle (3 per particle; zero for walls), from the pair list of x^n.
void shiftParticles(const IsphContext &ctx, double dt, std::vector<double> *shift);

} // namespace granular_isph
