// Reading and validation of the scene options: domain, periodicity, box and cylinder primitives,
// rotation, import.
#include "granular_isph/config.hpp"
#include "granular_isph/errors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace granular_isph {

namespace {
// The option prefix of a primitive family (boxes and cylinders have the same three families).
template <class Family>
const char *familyName(Family f) {
  switch (f) {
  case Family::Fluid:
    return "fluid";
  case Family::Wall:
    return "wall";
  case Family::Solid:
    return "solid";
  }
  return "?";
}
const char *const face_names[] = {"xlo", "xhi", "ylo", "yhi", "zlo", "zhi"};
// kinds a wall or solid box can hold, in ParticleKind order after fluid
const char *const wall_kind_names[] = {"wall", "structure", nullptr};
constexpr int max_boxes_per_family = 64;

// <name>_kind of a wall or solid primitive: wall, or structure (a force probe)
PetscErrorCode readWallKind(OptionContext ctx, const std::string &name, int *kind) {
  PetscFunctionBeginUser;
  int choice = *kind - kWall;
  PetscCall(readChoice(
      ctx, (name + "_kind").c_str(),
      "particle kind; structure = force-measuring: the pressure force on it goes to probes/<name>.csv",
      wall_kind_names, &choice));
  *kind = kWall + choice;
  PetscFunctionReturn(0);
}

// <name>_layers of a wall primitive, 1 to 16
PetscErrorCode readLayers(OptionContext ctx, const std::string &name, const char *help, int *layers) {
  PetscFunctionBeginUser;
  PetscInt value = *layers;
  PetscCall(readInt(ctx, (name + "_layers").c_str(), help, &value));
  GISPH_INPUT_CHECK(value >= 1 && value <= 16, "%s_layers %d: must be in [1, 16]", name.c_str(),
                    static_cast<int>(value));
  *layers = static_cast<int>(value);
  PetscFunctionReturn(0);
}

PetscErrorCode parseFaces(const std::string &option, const std::string &text, int dim,
                          std::array<bool, 6> *faces) {
  PetscFunctionBeginUser;
  faces->fill(false);
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    const std::string token = text.substr(start, end - start);
    int found = -1;
    for (int f = 0; f < 2 * dim; ++f)
      if (token == face_names[f]) found = f;
    GISPH_INPUT_CHECK(found >= 0, "%s %s: unknown face '%s'; allowed: comma-separated list of %s",
                      option.c_str(), text.c_str(), token.c_str(),
                      dim == 2 ? "xlo,xhi,ylo,yhi" : "xlo,xhi,ylo,yhi,zlo,zhi");
    (*faces)[found] = true;
    start = end + 1;
  }
  PetscFunctionReturn(0);
}

// Reads -<family>_box_<k> for k = 0, 1, ... until the first one that is not given.
PetscErrorCode readBoxes(OptionContext ctx, BoxPrimitive::Family family) {
  PetscFunctionBeginUser;
  Config *c = ctx.config;
  const int d = c->dim;
  for (int k = 0; k < max_boxes_per_family; ++k) {
    BoxPrimitive box;
    box.family = family;
    box.index = k;
    box.kind = family == BoxPrimitive::Family::Fluid ? kFluid : kWall;
    const std::string name = box.optionName();
    std::string help;
    if (family == BoxPrimitive::Family::Fluid)
      help = "fluid block filled on the dx lattice: xlo,ylo[,zlo],xhi,yhi[,zhi] [m] (numbered from 0)";
    else if (family == BoxPrimitive::Family::Wall)
      help = "container: wall layers outside the faces of xlo,ylo[,zlo],xhi,yhi[,zhi] [m] (numbered from 0)";
    else
      help = "solid block of wall particles filling xlo,ylo[,zlo],xhi,yhi[,zhi] [m] (numbered from 0)";
    double corners[6] = {0, 0, 0, 0, 0, 0};
    PetscBool set = PETSC_FALSE;
    PetscCall(readRealVector(ctx, name.c_str(), help.c_str(), 2 * d, corners, &set));
    if (!set && !(c->help && k == 0)) {
      // The help entry of box 0 documents the family; remove the placeholder it recorded.
      for (auto it = c->effective.begin(); it != c->effective.end(); ++it)
        if (it->first == name) {
          c->effective.erase(it);
          break;
        }
      break;
    }
    for (int a = 0; a < d; ++a) {
      box.lo[a] = corners[a];
      box.hi[a] = corners[d + a];
      GISPH_INPUT_CHECK(!set || box.hi[a] > box.lo[a],
                        "%s: upper corner must exceed lower corner in every direction "
                        "(direction %d: %g <= %g)",
                        name.c_str(), a, box.hi[a], box.lo[a]);
    }
    if (family == BoxPrimitive::Family::Fluid) {
      PetscCall(readRealVector(ctx, (name + "_velocity").c_str(), "initial velocity of this block [m/s]", d,
                               box.velocity.data(), nullptr));
    } else {
      // walls do not move; a velocity along a periodic direction makes a wall that slides along
      // itself (the lid of a shear cell), which the no-slip condition sees
      PetscCall(readRealVector(ctx, (name + "_velocity").c_str(),
                               "velocity of these wall particles, which keep their positions (a wall "
                               "sliding along itself, e.g. a shear-cell lid) [m/s]",
                               d, box.velocity.data(), nullptr));
      PetscCall(readWallKind(ctx, name, &box.kind));
    }
    if (family == BoxPrimitive::Family::Wall) {
      PetscCall(readLayers(ctx, name, "number of wall particle layers [-]", &box.layers));
      std::string faces = d == 2 ? "xlo,xhi,ylo,yhi" : "xlo,xhi,ylo,yhi,zlo,zhi";
      PetscCall(readString(ctx, (name + "_faces").c_str(), "faces that carry wall layers", &faces));
      PetscCall(parseFaces(name + "_faces", faces, d, &box.faces));
    } else if (family == BoxPrimitive::Family::Solid) {
      std::string faces = d == 2 ? "xlo,xhi,ylo,yhi" : "xlo,xhi,ylo,yhi,zlo,zhi";
      PetscCall(readString(ctx, (name + "_faces").c_str(),
                           "faces the fluid can touch: the wall normals point out through the nearest of "
                           "these (leave out a face that rests on another wall)",
                           &faces));
      PetscCall(parseFaces(name + "_faces", faces, d, &box.faces));
    }
    if (set)
      c->boxes.push_back(box);
    else
      break; // -help without boxes: box 0's options were listed
  }
  PetscFunctionReturn(0);
}

// The axis of a cylinder from its two end centres: exactly one coordinate may differ.
PetscErrorCode cylinderAxis(const std::string &name, const double *ends, CylinderPrimitive *cyl) {
  PetscFunctionBeginUser;
  int differing = 0;
  for (int a = 0; a < 3; ++a)
    if (ends[a] != ends[3 + a]) {
      ++differing;
      cyl->axis = a;
    }
  GISPH_INPUT_CHECK(differing > 0, "%s %g,%g,%g,%g,%g,%g: the two end centres coincide (zero axis)",
                    name.c_str(), ends[0], ends[1], ends[2], ends[3], ends[4], ends[5]);
  GISPH_INPUT_CHECK(differing == 1,
                    "%s %g,%g,%g,%g,%g,%g: the axis must be parallel to x, y or z (the end centres may "
                    "differ in one coordinate); turn the scene with -scene_rotate_deg for another direction",
                    name.c_str(), ends[0], ends[1], ends[2], ends[3], ends[4], ends[5]);
  const int a = cyl->axis;
  for (int b = 0; b < 3; ++b) cyl->start[b] = ends[b];
  cyl->start[a] = std::min(ends[a], ends[3 + a]);
  cyl->length = std::abs(ends[3 + a] - ends[a]);
  PetscFunctionReturn(0);
}

// Reads -<family>_cylinder_<k> for k = 0, 1, ... until the first one that is not given.
PetscErrorCode readCylinders(OptionContext ctx, CylinderPrimitive::Family family) {
  PetscFunctionBeginUser;
  Config *c = ctx.config;
  for (int k = 0; k < max_boxes_per_family; ++k) {
    CylinderPrimitive cyl;
    cyl.family = family;
    cyl.index = k;
    cyl.kind = family == CylinderPrimitive::Family::Fluid ? kFluid : kWall;
    const std::string name = cyl.optionName();
    std::string help;
    if (family == CylinderPrimitive::Family::Fluid)
      help = "3D fluid cylinder, the centres of its end faces x0,y0,z0,x1,y1,z1 (axis along x, y or z) [m] "
             "(numbered from 0)";
    else if (family == CylinderPrimitive::Family::Wall)
      help = "3D pipe: wall layers outside the curved surface of the cylinder x0,y0,z0,x1,y1,z1 (open ends) "
             "[m] (numbered from 0)";
    else
      help = "3D solid rod of wall particles filling the cylinder x0,y0,z0,x1,y1,z1 [m] (numbered from 0)";
    double ends[6] = {0, 0, 0, 0, 0, 0};
    PetscBool set = PETSC_FALSE;
    PetscCall(readRealVector(ctx, name.c_str(), help.c_str(), 6, ends, &set));
    if (!set && !(c->help && k == 0)) {
      // The help entry of cylinder 0 documents the family; remove the placeholder it recorded.
      for (auto it = c->effective.begin(); it != c->effective.end(); ++it)
        if (it->first == name) {
          c->effective.erase(it);
          break;
        }
      break;
    }
    GISPH_INPUT_CHECK(!set || c->dim == 3, "%s: cylinders are 3D primitives; give -dim 3", name.c_str());
    if (set) PetscCall(cylinderAxis(name, ends, &cyl));
    PetscCall(readReal(ctx, (name + "_radius").c_str(), "radius of this cylinder [m]", &cyl.radius));
    GISPH_INPUT_CHECK(!set || cyl.radius > 0, "%s_radius %g: must be > 0 [m]", name.c_str(), cyl.radius);
    if (family == CylinderPrimitive::Family::Fluid) {
      PetscCall(readRealVector(ctx, (name + "_velocity").c_str(), "initial velocity of this cylinder [m/s]",
                               3, cyl.velocity.data(), nullptr));
    } else {
      PetscCall(readWallKind(ctx, name, &cyl.kind));
    }
    if (family == CylinderPrimitive::Family::Wall) {
      PetscCall(readLayers(ctx, name, "number of radial wall particle layers [-]", &cyl.layers));
    }
    if (set)
      c->cylinders.push_back(cyl);
    else
      break; // -help without cylinders: cylinder 0's options were listed
  }
  PetscFunctionReturn(0);
}

const char *const cylinder_lattice_names[] = {"cartesian", "rings", nullptr};
} // namespace

std::string BoxPrimitive::optionName() const {
  return std::string("-") + familyName(family) + "_box_" + std::to_string(index);
}

std::string CylinderPrimitive::optionName() const {
  return std::string("-") + familyName(family) + "_cylinder_" + std::to_string(index);
}

PetscErrorCode sceneOptionsFromOptions(MPI_Comm comm, Config *c) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, nullptr, "granular_isph: scene (domain, primitives, import)", nullptr);
  OptionContext ctx{PetscOptionsObject, c};
  const int d = c->dim;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  PetscBool lo_set = PETSC_FALSE, hi_set = PETSC_FALSE;
  PetscCall(
      readRealVector(ctx, "-domain_lo",
                     "lower corner of the domain x,y[,z] [m] (default: particle bounds - dx/2 - 4 supports)",
                     d, lo, &lo_set));
  PetscCall(
      readRealVector(ctx, "-domain_hi",
                     "upper corner of the domain x,y[,z] [m] (default: particle bounds + dx/2 + 4 supports)",
                     d, hi, &hi_set));
  GISPH_INPUT_CHECK(lo_set == hi_set, "-domain_lo and -domain_hi: give both or neither");
  c->domain_given = lo_set;
  if (c->domain_given)
    for (int a = 0; a < d; ++a) {
      GISPH_INPUT_CHECK(hi[a] > lo[a],
                        "-domain_hi: must exceed -domain_lo in every direction (direction %d: %g <= %g)", a,
                        hi[a], lo[a]);
      c->domain_lo[a] = lo[a];
      c->domain_hi[a] = hi[a];
    }
  {
    PetscCall(checkOptionParsable("-periodic", "periodic directions", OptionValueType::Bool));
    PetscBool periodic[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
    PetscInt n = 3;
    PetscBool set = PETSC_FALSE;
    PetscCall(PetscOptionsBoolArray("-periodic", "periodic directions, one boolean per direction, e.g. 1,0",
                                    nullptr, periodic, &n, &set));
    GISPH_INPUT_CHECK(!set || n == d, "-periodic: needs %d comma-separated booleans, got %d", d,
                      static_cast<int>(n));
    std::string text;
    for (int a = 0; a < d; ++a) {
      c->periodic[a] = periodic[a];
      text += std::string(a ? "," : "") + (periodic[a] ? "1" : "0");
      GISPH_INPUT_CHECK(!periodic[a] || c->domain_given,
                        "-periodic: direction %d is periodic, so -domain_lo/-domain_hi must give its period",
                        a);
    }
    c->record("-periodic", text);
  }
  PetscCall(readReal(ctx, "-repartition_threshold",
                     "repartition when max/mean owned particles per rank exceeds this [-]",
                     &c->repartition_threshold));
  GISPH_INPUT_CHECK(c->repartition_threshold >= 1.0, "-repartition_threshold %g: must be >= 1",
                    c->repartition_threshold);
  PetscCall(readBool(ctx, "-balance_fluid",
                     "the partition balances the fluid particles (the rows of both linear systems) over the "
                     "ranks as well as all particles; the imbalance is the larger of the two",
                     &c->balance_fluid));
  PetscCall(readBoxes(ctx, BoxPrimitive::Family::Fluid));
  PetscCall(readBoxes(ctx, BoxPrimitive::Family::Wall));
  PetscCall(readBoxes(ctx, BoxPrimitive::Family::Solid));
  PetscCall(readCylinders(ctx, CylinderPrimitive::Family::Fluid));
  PetscCall(readCylinders(ctx, CylinderPrimitive::Family::Wall));
  PetscCall(readCylinders(ctx, CylinderPrimitive::Family::Solid));
  PetscCall(flumeSceneFromOptions(ctx));
  if (!c->cylinders.empty() || c->help) {
    int lattice = static_cast<int>(c->cylinder_lattice);
    PetscCall(readChoice(ctx, "-cylinder_lattice",
                         "particles of cylinders: the dx lattice cut by the radius, or rings of spacing dx",
                         cylinder_lattice_names, &lattice));
    c->cylinder_lattice = static_cast<CylinderLattice>(lattice);
  }
  PetscCall(readReal(ctx, "-scene_rotate_deg",
                     "rotation of every box and cylinder primitive about the axis [deg]", &c->rotate_deg));
  if (c->rotate_deg != 0.0 || c->help) {
    PetscCall(readRealVector(ctx, "-scene_rotate_origin", "point on the rotation axis x,y[,z] [m]", d,
                             c->rotate_origin.data(), nullptr));
    if (d == 3 || c->help) {
      PetscCall(readRealVector(ctx, "-scene_rotate_axis", "rotation axis x,y,z [-]", 3, c->rotate_axis.data(),
                               nullptr));
      const double n =
          std::sqrt(c->rotate_axis[0] * c->rotate_axis[0] + c->rotate_axis[1] * c->rotate_axis[1] +
                    c->rotate_axis[2] * c->rotate_axis[2]);
      GISPH_INPUT_CHECK(n > 0, "-scene_rotate_axis: must not be the zero vector");
      for (auto &v : c->rotate_axis) v /= n;
    }
  }
  PetscCall(readString(ctx, "-scene_file", "HDF5 particle file in the output layout to import (last step)",
                       &c->scene_file));
  if (!c->scene_file.empty()) {
    FILE *f = std::fopen(c->scene_file.c_str(), "rb");
    GISPH_INPUT_CHECK(f != nullptr, "-scene_file %s: file cannot be opened for reading",
                      c->scene_file.c_str());
    std::fclose(f);
  }
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}

} // namespace granular_isph
