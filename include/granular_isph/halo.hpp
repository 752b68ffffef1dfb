#pragma once
// The halo plan: which owned particles each rank copies to its neighbours, built once per neighbour
// rebuild. A rank receives every particle of the cells adjacent to its own (periodic images
// included, as ghosts with shifted positions). After the build, any field is gathered owner -> ghost
// through one PetscSF (roots: owned particles, leaves: ghost slots), and ghost contributions can be
// summed back to their owners.
//
// Parallel machinery only: no physics here.
#include "granular_isph/domain.hpp"

#include <petscsf.h>

#include <map>

namespace granular_isph {

class Halo {
public:
  Halo() = default;
  Halo(const Halo &) = delete;
  Halo &operator=(const Halo &) = delete;
  ~Halo();

  // Builds the plan from the owned particles and appends the ghosts to the store, with every kHalo
  // field filled. Collective. The store must hold owned particles only, positions inside the domain.
  PetscErrorCode build(const Domain &domain, ParticleStore *store, int position);

  // Copies a real field (any ncomp) from owners to ghosts; positions get their periodic shifts.
  PetscErrorCode gatherReal(ParticleStore *store, int handle);
  PetscErrorCode gatherInt(ParticleStore *store, int handle);
  // Adds each ghost's values of a real field to its owner's (ghost values are left as they are).
  PetscErrorCode scatterAddReal(ParticleStore *store, int handle);

  std::size_t numGhosts() const { return shifts_.size() / 3; }
  // Ranks this rank receives ghosts from (itself included for periodic images).
  const std::vector<int> &sourceRanks() const { return source_ranks_; }

private:
  PetscErrorCode destroy();
  PetscErrorCode unitFor(int ncomp, MPI_Datatype *unit);
  void applyShifts(ParticleStore *store) const;

  MPI_Comm comm_ = MPI_COMM_NULL;
  PetscSF sf_ = nullptr;
  int position_ = -1;
  std::vector<double> shifts_; // 3 per ghost [m]
  std::vector<int> source_ranks_;
  std::map<int, MPI_Datatype> units_;
};

// Numbers the selected owned particles 0, 1, ... across the ranks (rank order) into the integer field
// `rows` (-1 for the others), copies the numbers to the ghosts, and returns the local count.
PetscErrorCode numberSelectedRows(MPI_Comm comm, const std::vector<char> &selected, int rows,
                                  ParticleStore *store, Halo *halo, PetscInt *nlocal);

} // namespace granular_isph
