#include "granular_isph/particles.hpp"

#include <cstring>
#include <stdexcept>

namespace granular_isph {

int ParticleStore::addReal(const std::string &name, int ncomp, unsigned flags) {
  if (findReal(name) >= 0 || findInt(name) >= 0) throw std::logic_error("field registered twice: " + name);
  reals_.push_back({name, ncomp, flags, std::vector<double>(ncomp * numLocal(), 0.0)});
  return static_cast<int>(reals_.size()) - 1;
}

int ParticleStore::addInt(const std::string &name, unsigned flags) {
  if (findReal(name) >= 0 || findInt(name) >= 0) throw std::logic_error("field registered twice: " + name);
  ints_.push_back({name, flags, std::vector<std::int64_t>(numLocal(), 0)});
  return static_cast<int>(ints_.size()) - 1;
}

int ParticleStore::findReal(const std::string &name) const {
  for (std::size_t k = 0; k < reals_.size(); ++k)
    if (reals_[k].name == name) return static_cast<int>(k);
  return -1;
}

int ParticleStore::findInt(const std::string &name) const {
  for (std::size_t k = 0; k < ints_.size(); ++k)
    if (ints_[k].name == name) return static_cast<int>(k);
  return -1;
}

void ParticleStore::resize(std::size_t owned, std::size_t ghosts) {
  for (auto &f : reals_) {
    f.data.resize(f.ncomp * owned);
    f.data.resize(f.ncomp * (owned + ghosts), 0.0);
  }
  for (auto &f : ints_) {
    f.data.resize(owned);
    f.data.resize(owned + ghosts, 0);
  }
  owned_ = owned;
  ghosts_ = ghosts;
}

void ParticleStore::permuteOwned(const std::vector<std::size_t> &order) {
  const std::size_t n = order.size();
  for (auto &f : reals_) {
    const std::size_t c = static_cast<std::size_t>(f.ncomp);
    if (spare_reals_.size() <= c) spare_reals_.resize(c + 1);
    std::vector<double> &next = spare_reals_[c];
    next.resize(c * n);
    double *out = next.data();
    const double *in = f.data.data();
    if (c == 1) {
      for (std::size_t k = 0; k < n; ++k) out[k] = in[order[k]];
    } else if (c == 3) {
      for (std::size_t k = 0; k < n; ++k)
        for (std::size_t a = 0; a < 3; ++a) out[3 * k + a] = in[3 * order[k] + a];
    } else {
      for (std::size_t k = 0; k < n; ++k) std::memcpy(&out[c * k], &in[c * order[k]], sizeof(double) * c);
    }
    f.data.swap(next);
  }
  for (auto &f : ints_) {
    spare_ints_.resize(n);
    for (std::size_t k = 0; k < n; ++k) spare_ints_[k] = f.data[order[k]];
    f.data.swap(spare_ints_);
  }
  owned_ = order.size();
  ghosts_ = 0;
}

std::size_t ParticleStore::bytesPerParticle(unsigned flag) const {
  std::size_t bytes = 0;
  for (const auto &f : reals_)
    if (f.flags & flag) bytes += sizeof(double) * f.ncomp;
  for (const auto &f : ints_)
    if (f.flags & flag) bytes += sizeof(std::int64_t);
  return bytes;
}

void ParticleStore::pack(std::size_t i, unsigned flag, std::vector<char> *buffer) const {
  for (const auto &f : reals_)
    if (f.flags & flag) {
      const char *p = reinterpret_cast<const char *>(&f.data[f.ncomp * i]);
      buffer->insert(buffer->end(), p, p + sizeof(double) * f.ncomp);
    }
  for (const auto &f : ints_)
    if (f.flags & flag) {
      const char *p = reinterpret_cast<const char *>(&f.data[i]);
      buffer->insert(buffer->end(), p, p + sizeof(std::int64_t));
    }
}

const char *ParticleStore::unpack(std::size_t i, unsigned flag, const char *cursor) {
  for (auto &f : reals_)
    if (f.flags & flag) {
      std::memcpy(&f.data[f.ncomp * i], cursor, sizeof(double) * f.ncomp);
      cursor += sizeof(double) * f.ncomp;
    }
  for (auto &f : ints_)
    if (f.flags & flag) {
      std::memcpy(&f.data[i], cursor, sizeof(std::int64_t));
      cursor += sizeof(std::int64_t);
    }
  return cursor;
}

CoreFields registerCoreFields(ParticleStore *store) {
  CoreFields f;
  const unsigned all = kMigrate | kHalo | kOutput;
  f.position = store->addReal("position", 3, all);
  f.velocity = store->addReal("velocity", 3, all);
  f.pressure = store->addReal("pressure", 1, all);
  f.density = store->addReal("density", 1, all);
  f.viscosity = store->addReal("viscosity", 1, all);
  f.shear_rate = store->addReal("shear_rate", 1, kMigrate | kOutput);
  f.mass = store->addReal("mass", 1, kMigrate | kHalo);
  f.id = store->addInt("id", all);
  f.kind = store->addInt("kind", all);
  f.global_row = store->addInt("global_row", kHalo);
  f.wall_normal = store->addReal("wall_normal", 3, kMigrate | kHalo);
  f.wall_depth = store->addReal("wall_depth", 1, kMigrate | kHalo);
  f.free_surface = store->addReal("free_surface", 1, kMigrate | kHalo | kOutput); // migrated: hysteresis
  f.velocity_star = store->addReal("velocity_star", 3, kHalo);
  f.surface_normal = store->addReal("surface_normal", 3, kHalo);
  // carried: the next step maps its rows to this step's ones through it (preconditioner reuse)
  f.fluid_row = store->addInt("fluid_row", kHalo | kCarry);
  f.structure = store->addInt("structure", kMigrate);
  return f;
}

} // namespace granular_isph
