#pragma once
// The wall-bounded channel several MPI tests build: periodic in x (and z in 3D), 0.3 m long and 0.2 m
// high, 3 wall layers below and above, no free surface, body force 1 m/s2 along x, no output.
#include "granular_isph/config.hpp"

#include <string>
#include <unistd.h>

namespace granular_isph {

// A scratch output directory of one test run (per ctest process, so parallel tests do not collide).
inline std::string scratchDir(const std::string &name) {
  return "/tmp/granular_isph_test_" + name + "_" + std::to_string(getppid());
}

inline Config wallChannel(int dim, const std::string &name) {
  Config c;
  c.dim = dim;
  c.dx = dim == 2 ? 0.01 : 0.02;
  c.gravity = {1.0, 0.0, 0.0};
  c.domain_given = true;
  c.domain_lo = {0, -3 * c.dx, 0};
  c.domain_hi = {0.3, 0.2 + 3 * c.dx, dim == 3 ? 0.2 : 0};
  c.periodic = {true, false, dim == 3};
  BoxPrimitive fluid;
  fluid.lo = {0, 0, 0};
  fluid.hi = {0.3, 0.2, dim == 3 ? 0.2 : 0};
  c.boxes.push_back(fluid);
  BoxPrimitive walls = fluid;
  walls.family = BoxPrimitive::Family::Wall;
  walls.kind = kWall;
  walls.faces = {false, false, true, true, false, false};
  c.boxes.push_back(walls);
  c.free_surface_method = FreeSurfaceMethod::None;
  c.output_dir = scratchDir(name);
  c.output_interval = 1e9;
  return c;
}

} // namespace granular_isph
