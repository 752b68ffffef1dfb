#pragma once
// What every part of one ISPH step reads: the state after the neighbour rebuild. Pair weights use the
// lattice volume V = dx^dim for every particle, so the matrices scaled by V_i are symmetric.
#include "granular_isph/config.hpp"
#include "granular_isph/kernel.hpp"
#include "granular_isph/neighbors.hpp"
#include "granular_isph/particles.hpp"
#include "granular_isph/rheology.hpp"

#include <cmath>
#include <vector>

namespace granular_isph {

struct IsphContext {
  const Config *config = nullptr;
  ParticleStore *store = nullptr;
  const CoreFields *f = nullptr;
  const NeighborList *pairs = nullptr;
  const Kernel *kernel = nullptr;
  std::vector<std::size_t> fluid; // owned fluid particles in row order
  // for every row, its row in the previous step's systems (< 0: none); empty: unknown
  std::vector<PetscInt> rows_before;
  const double *L = nullptr; // kernel-correction matrices, 9 per owned particle
  // grad p^n of the fluid particles in row order (3 each): computed once per step, used by the
  // predictor and removed again before the PPE
  std::vector<double> old_pressure_gradient;
  // per row: 1 where a neighbour is a wall or structure particle (correctionsAndOldPressureGradient fills
  // it); the wall guards scan only those rows' pairs. Empty: every row is scanned.
  std::vector<char> wall_neighbour;
  bool mayTouchWall(std::size_t row) const { return wall_neighbour.empty() || wall_neighbour[row]; }
  // -wall_pressure tangent_extrapolated: per local particle (3 each), the gradient whose wall-tangential
  // part the wall pairs of a fluid particle carry (correctionsAndOldPressureGradient fills the fluid's).
  // Empty: the hydrostatic rule.
  std::vector<double> wall_tangent_gradient;
  double volume = 0.0;          // dx^dim
  double eta2 = 0.0;            // (0.01 h)^2, guards r -> 0 in the Laplacian
  double laplacian_scale = 1.0; // makes the Morris Laplacian exact for |x|^2 on a full lattice
  long long step = 0;
  // Viscosity of every local particle (ghosts too) when it varies; null: the constant -nu.
  const double *viscosity = nullptr;
  // the viscous solve's initial guess is v^n + dt viscous_rate (the particle's last (v* - v^n) / dt;
  // -visc_guess last_increment), else v^n; per owned particle, 3 components
  const double *viscous_rate = nullptr;

  // x_ij = x_i - x_j and its squared length.
  double pair(std::size_t i, int j, double *xij) const {
    const double *x = store->real(f->position);
    double r2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      xij[a] = x[3 * i + a] - x[3 * static_cast<std::size_t>(j) + a];
      r2 += xij[a] * xij[a];
    }
    return r2;
  }
  // Morris Laplacian weight c_ij >= 0: (lap f)_i = sum_j c_ij (f_j - f_i).
  double laplacianWeight(std::int64_t k, double r2) const {
    return -2.0 * laplacian_scale * volume * pairs->f[k] * r2 / (r2 + eta2);
  }
  // nu of the pair (i, j) in the viscous operator: the pairwise mean of two fluid particles, nu_i
  // against a wall (walls carry no viscosity of their own).
  double pairNu(std::size_t i, int j) const {
    if (!viscosity) return config->nu;
    return isFluid(j) ? pairViscosity(config->rheo.viscosity_mean, viscosity[i], viscosity[j]) : viscosity[i];
  }
  bool isFluid(int j) const { return store->integer(f->kind)[j] == kFluid; }
};

} // namespace granular_isph
