#pragma once
// Boundary treatments of the ISPH step that need no linear solve:
//  - the reference density of a full lattice support, so that a particle inside a regular lattice has
//    exactly rho0 (the kernel's lattice sum is not exactly 1, see docs/theory.md);
//  - free-surface detection (Dirichlet p = 0 for the PPE): rho_i / rho0 < threshold (density), or
//    div r = -sum_j V_j x_ij . grad_i W_ij < threshold (div_r; Lee et al. 2008,
//    doi 10.1016/j.jcp.2008.01.006);
//  - the no-slip factor of a fluid-wall pair (Morris, Fox & Zhu 1997, doi 10.1006/jcph.1997.5776): the
//    wall particle B at depth d_B behind the wall carries v_B = v_w - (d_B / d_a)(v_a - v_w), so
//    v_a - v_B = beta (v_a - v_w) with beta = min(beta_max, 1 + d_B / d_a).
#include "granular_isph/config.hpp"
#include "granular_isph/kernel.hpp"
#include "granular_isph/neighbors.hpp"

namespace granular_isph {

// sum_j W(|x_j|) dx^dim over a regular lattice through the origin (the summation density of a full
// support is rho0 times this).
double latticeKernelSum(const Kernel &kernel, double dx);

// sum_j V W_ij over a lattice half-space of fluid seen from the first wall layer (the fluid's nearest
// layer one spacing away along the normal): what a wetted wall particle's kernel sum is.
double latticeWallKernelSum(const Kernel &kernel, double dx);

// 2 dim / sum_j c_j |x_j|^2 over a regular lattice, c_j the Morris weight -2 V F r^2/(r^2 + eta^2):
// the factor that makes the Morris Laplacian of |x|^2 exactly 2 dim on a full lattice. Without it the
// Laplacian carries a bias that depends on h/dx only (-0.27 % in 2D at h/dx 1.5) and so does not
// vanish as dx -> 0 at fixed h/dx.
double latticeLaplacianScale(const Kernel &kernel, double dx, double eta2);

// Flags owned fluid particles on the free surface (1.0) and returns the local count. Walls count as
// neighbours, so a wall never makes a surface.
std::size_t detectFreeSurface(const Config &config, const NeighborList &pairs, const ParticleStore &store,
                              const CoreFields &f, double *flags);

// Whether the fluid particle at x_a lies on the side that the normal n_B of wall particle B points
// to. Always so for a container; not for a thin solid block seen from across it: the back row of the
// flume's end wall (normal out through the back face, 3 dx away) gave fluid particles in front of the
// block a face distance of -3 dx, so the contact guard took the wrong face and let them into the block,
// and the no-slip factor took its cap (docs/theory.md 9.3). Such a wall particle has no face
// geometry for that fluid particle.
inline bool facesWall(const double *x_a, const double *x_b, const double *n_b) {
  double s = 0.0;
  for (int k = 0; k < 3; ++k) s += n_b[k] * (x_a[k] - x_b[k]);
  return s > 0.0;
}

// beta for fluid particle at x_a next to wall particle B (normal n_B into the fluid, depth d_B).
inline double noSlipFactor(const double *x_a, const double *x_b, const double *n_b, double d_b,
                           double beta_max, double dx) {
  // a wall particle without geometry (imported), or whose face looks away: v_B = v_w
  if (d_b <= 0.0 || !facesWall(x_a, x_b, n_b)) return 1.0;
  double d_a = -d_b;
  for (int k = 0; k < 3; ++k) d_a += n_b[k] * (x_a[k] - x_b[k]);
  d_a = d_a > 0.05 * dx ? d_a : 0.05 * dx;
  const double beta = 1.0 + d_b / d_a;
  return beta < beta_max ? beta : beta_max;
}

// The part of u tangential to the face of wall particle B, (I - n_B n_B) u: the no-slip wall term acts
// on this part only. At a no-slip wall du_n/dn = -div_t u_t = 0 for an incompressible flow, so the
// normal viscous stress vanishes there and a mirror velocity v_B = v_w - (d_B/d_a)(v_a - v_w) is right
// for the tangential components only; for the normal one it braked a particle approaching the wall by
// viscosity, which the pressure (the PPE's wall pairs) must do (docs/theory.md 9.1). A wall particle
// without geometry (n = 0) keeps the whole u.
inline void tangentialPart(const double *n_b, const double *u, double *out) {
  const double un = n_b[0] * u[0] + n_b[1] * u[1] + n_b[2] * u[2];
  for (int k = 0; k < 3; ++k) out[k] = u[k] - un * n_b[k];
}

} // namespace granular_isph
