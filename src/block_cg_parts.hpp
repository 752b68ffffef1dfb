#pragma once
// What the two block CG solvers (block_cg.cpp: Jacobi; block_ssor_cg.cpp: SSOR) share: their log
// events and the interleaving of the columns.

#include <petscmat.h>

#include <vector>

namespace granular_isph {
namespace block_cg {

struct Events {
  PetscLogEvent solve, ssor_solve, product, ssor_apply, ssor_setup;
};
// BlockJacobiCG / BlockSsorCG (the whole solve), BlockMatMult (the products with A, which PETSc logs
// inside MatMult: apart, so that MatMult's mean time stays that of the single-vector products) and
// BlockSsorApply (the SSOR solve's preconditioned products: two sweeps, not a MatMult) and
// BlockSsorSetUp (the sweep order, the lower triangle's copy, the off-rank split and the ghost scatter)
const Events &events();

// x_c of the k separate vectors into (or out of) the interleaved vector X: X[k i + c] = x_c[i]
PetscErrorCode interleave(const std::vector<Vec> &x, Vec X, bool into);

} // namespace block_cg
} // namespace granular_isph
