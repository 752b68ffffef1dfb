#pragma once
// Domain decomposition: the background cell grid is partitioned with METIS (graph of adjacent cells,
// vertex weight = particles in the cell), and a particle belongs to the rank that owns its cell.
// Migration moves particles whose cell changed owner; repartitioning happens when the load imbalance
// (max over mean of owned particles per rank) passes -repartition_threshold.
//
// A second class of particles can be balanced as well (balanceAlso): METIS then balances two
// constraints at once, all particles and the class, and the imbalance is the larger of the two.
//
// Parallel machinery only: no physics here.
#include "granular_isph/cell_grid.hpp"
#include "granular_isph/particles.hpp"

#include <petscsys.h>

#include <vector>

namespace granular_isph {

struct MigrationStats {
  std::int64_t sent = 0;  // particles that changed rank (global)
  std::int64_t lost = 0;  // particles removed because they left the domain (global)
  std::int64_t total = 0; // owned particles after migration (global)
  std::int64_t max_owned = 0;
  // max / mean owned particles per rank; with a balanced class, the larger of that and the class's
  // max / mean (a class without particles anywhere counts as balanced)
  double imbalance = 1.0;
  double class_imbalance = 1.0; // the class's alone (1 without a class)
};

class Domain {
public:
  Domain(MPI_Comm comm, const CellGrid &grid);

  const CellGrid &grid() const { return grid_; }
  MPI_Comm comm() const { return comm_; }
  const std::vector<int> &cellOwner() const { return cell_owner_; }
  // Restores a saved ownership map (restart on the same rank count and grid).
  PetscErrorCode setCellOwner(const std::vector<int> &owner);
  int repartitionCount() const { return repartitions_; }
  // Balances also the particles whose integer field `field` equals `value`, besides all particles (the
  // simulation: the fluid particles, which carry the rows of both linear systems). Takes effect at
  // the next partition and migrate.
  void balanceAlso(int field, std::int64_t value) {
    class_field_ = field;
    class_value_ = value;
  }

  // Partitions the cells by the current particle distribution (collective) and counts it.
  PetscErrorCode partition(const ParticleStore &store, int position);
  // Wraps periodic positions, removes particles outside non-periodic faces, sends every particle to
  // the owner of its cell, then orders owned particles by (cell, id) so the order does not depend on
  // history (restart reproduces it). Drops ghosts. Sets global_row = first row of this rank + index.
  PetscErrorCode migrate(ParticleStore *store, int position, int id, int global_row, MigrationStats *stats);
  // Repartitions and migrates when stats.imbalance exceeds threshold; `done` tells whether it did.
  PetscErrorCode rebalanceIfNeeded(ParticleStore *store, int position, int id, int global_row,
                                   double threshold, MigrationStats *stats, PetscBool *done);

private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  CellGrid grid_;
  std::vector<int> cell_owner_;
  int repartitions_ = 0;
  int class_field_ = -1; // -1: no second class
  std::int64_t class_value_ = 0;
  bool inClass(const ParticleStore &store, std::size_t i) const {
    return class_field_ >= 0 && store.integer(class_field_)[i] == class_value_;
  }
};

} // namespace granular_isph
