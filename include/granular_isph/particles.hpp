#pragma once
// Particle storage: one contiguous array per named field (structure of arrays). Owned particles come
// first, then ghost (halo) copies, grouped by owning rank in the order the halo plan gives them.
//
// Each field carries flags: kMigrate fields travel with a particle to its new owner and are part of a
// checkpoint, kHalo fields are copied to ghosts at neighbour rebuild, kOutput fields are written to
// fields.h5 under their name; kCarry fields travel with a particle like kMigrate ones but are not part of a
// checkpoint (state derived from one step that the next step reads, e.g. the matrix row of last step).
// kMigrate | kRestartOptional: checkpointed, but a checkpoint without the field (an older one, or one of a
// run that did not need it) restarts with zeros.
// Real fields hold `ncomp` doubles per particle; integer fields one int64.
#include <cstdint>
#include <string>
#include <vector>

namespace granular_isph {

enum FieldFlag : unsigned { kMigrate = 1u, kHalo = 2u, kOutput = 4u, kCarry = 8u, kRestartOptional = 16u };

struct RealField {
  std::string name;
  int ncomp = 1;
  unsigned flags = 0;
  std::vector<double> data; // size() == ncomp * (owned + ghosts)
};

struct IntField {
  std::string name;
  unsigned flags = 0;
  std::vector<std::int64_t> data; // size() == owned + ghosts
};

class ParticleStore {
public:
  // Registers a field and returns its handle; all fields share the store's current size.
  int addReal(const std::string &name, int ncomp, unsigned flags);
  int addInt(const std::string &name, unsigned flags);
  int findReal(const std::string &name) const; // -1 when absent
  int findInt(const std::string &name) const;

  std::size_t numOwned() const { return owned_; }
  std::size_t numGhosts() const { return ghosts_; }
  std::size_t numLocal() const { return owned_ + ghosts_; }

  // Resizes every field; owned values up to min(old, new owned) are kept, ghosts are discarded.
  void resize(std::size_t owned, std::size_t ghosts);
  // Keeps the owned particles listed in `order` (in that order) and drops the ghosts.
  void permuteOwned(const std::vector<std::size_t> &order);

  double *real(int handle) { return reals_[handle].data.data(); }
  const double *real(int handle) const { return reals_[handle].data.data(); }
  std::int64_t *integer(int handle) { return ints_[handle].data.data(); }
  const std::int64_t *integer(int handle) const { return ints_[handle].data.data(); }

  std::vector<RealField> &realFields() { return reals_; }
  const std::vector<RealField> &realFields() const { return reals_; }
  std::vector<IntField> &intFields() { return ints_; }
  const std::vector<IntField> &intFields() const { return ints_; }

  // Bytes one particle occupies in the fields carrying `flag` (the migration/halo message size).
  std::size_t bytesPerParticle(unsigned flag) const;
  // Appends particle `i`'s fields carrying `flag` to `buffer`; unpack reads one particle back into slot `i`.
  void pack(std::size_t i, unsigned flag, std::vector<char> *buffer) const;
  const char *unpack(std::size_t i, unsigned flag, const char *cursor);

private:
  std::vector<RealField> reals_;
  std::vector<IntField> ints_;
  std::size_t owned_ = 0, ghosts_ = 0;
  // permuteOwned writes into these and swaps them with the fields: the fields' old arrays are the next
  // spares (one per component count), so a step allocates nothing and zero-fills nothing, and the
  // ghosts appended after it fit in the capacity
  std::vector<std::vector<double>> spare_reals_;
  std::vector<std::int64_t> spare_ints_;
};

// The fields every scene has. Physics modules register their own fields on top.
struct CoreFields {
  int position = -1;   // [m], 3 components (third 0 in 2D)
  int velocity = -1;   // [m/s], 3 components
  int pressure = -1;   // [Pa]
  int density = -1;    // [kg/m3], by kernel summation
  int viscosity = -1;  // kinematic [m2/s]
  int shear_rate = -1; // [1/s]
  int mass = -1;       // [kg] (per metre of depth in 2D)
  int id = -1;         // stable global id
  int kind = -1;       // ParticleKind
  int global_row = -1; // position of this particle in the global ordering of all particles
  // Wall geometry (set by the scene): unit normal pointing from the wall into the fluid, and the
  // particle's depth below the wall surface [m]. Used by the no-slip condition (Morris et al. 1997).
  int wall_normal = -1;
  int wall_depth = -1;
  int free_surface = -1;   // 1 where the particle is on the free surface (Dirichlet p = 0), else 0
  int velocity_star = -1;  // intermediate velocity of the predictor [m/s], 3 components
  int surface_normal = -1; // outward unit normal of free-surface particles (0 elsewhere)
  int fluid_row = -1;      // row of a fluid particle in the viscous and pressure systems, -1 otherwise
  int structure = -1;      // structure particles: the probe they belong to (structureProbeNames), else -1
};

// Registers the core fields on an empty store.
CoreFields registerCoreFields(ParticleStore *store);

} // namespace granular_isph
