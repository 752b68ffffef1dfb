#pragma once
// Checkpoints hold the whole state: every kMigrate field of every particle, the clock, the output
// history and the cell ownership map, so that `-restart FILE` on the same rank count continues with
// results identical to an uninterrupted run. Written to <file>.tmp and renamed.
#include "granular_isph/domain.hpp"
#include "granular_isph/output.hpp"

namespace granular_isph {

struct Clock {
  std::int64_t step = 0;
  double time = 0.0;
  double dt = 0.0;
  double next_output = 0.0;
  double next_checkpoint = 0.0;
};

PetscErrorCode writeCheckpoint(MPI_Comm comm, const std::string &path, const Config &config,
                               const ParticleStore &store, const Domain &domain, const Clock &clock,
                               const std::vector<OutputRecord> &history);

// The domain the checkpointed run used (a restart without -domain_lo/-domain_hi takes it).
PetscErrorCode readCheckpointDomain(MPI_Comm comm, const std::string &path, Vec3 *lo, Vec3 *hi);

// Reads the particles into `store` (an even share per rank, not yet migrated), the clock and the
// history; restores the cell ownership when the rank count and grid match (*owner_restored).
PetscErrorCode readCheckpoint(MPI_Comm comm, const std::string &path, const Config &config,
                              ParticleStore *store, Domain *domain, Clock *clock,
                              std::vector<OutputRecord> *history, PetscBool *owner_restored);

} // namespace granular_isph
