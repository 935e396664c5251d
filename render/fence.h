// The procedural cut-out of alpha-tested "fence" meshes, defined once.
//
// A fence is a square grid of square holes in its model's x-y plane:
//   hole(p) = fract(p.x * kFenceCellsPerUnit) < kFenceHoleDuty
//          && fract(p.y * kFenceCellsPerUnit) < kFenceHoleDuty
// (p in model space; z is ignored, so every face of a fence box that spans x
// and y is cut the same way). The GL passes discard fragments in holes and the
// CPU ray-cast oracle lets rays through them; both take the formula from here
// (the C++ function, and the GLSL snippet written from the same constants), so they cannot drift.
// Thread safety: pure functions and constants.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

#include <glm/vec3.hpp>

namespace wallsync::render {

inline constexpr double kFenceCellsPerUnit = 2.0;  // one hole + bar every 0.5 model units
inline constexpr double kFenceHoleDuty = 0.6;      // fraction of a cell that is hole, per axis

// Whether model-space point `p` lies in a hole of a fence mesh.
inline bool fence_hole(const glm::dvec3& p) {
  const double fx = p.x * kFenceCellsPerUnit - std::floor(p.x * kFenceCellsPerUnit);
  const double fy = p.y * kFenceCellsPerUnit - std::floor(p.y * kFenceCellsPerUnit);
  return fx < kFenceHoleDuty && fy < kFenceHoleDuty;
}

// GLSL (330 core) for the same test, `bool fence_hole(vec3 model_position)`,
// written from the constants above. Shaders paste it before main() and discard
// a fragment when u_alpha_tested != 0 and it holds.
inline std::string fence_hole_glsl() {
  char buf[384];
  std::snprintf(buf, sizeof buf,
                "const float kFenceCellsPerUnit = %.9e;\n"
                "const float kFenceHoleDuty = %.9e;\n"
                "bool fence_hole(vec3 p) {\n"
                "  vec2 f = fract(p.xy * kFenceCellsPerUnit);\n"
                "  return f.x < kFenceHoleDuty && f.y < kFenceHoleDuty;\n"
                "}\n",
                kFenceCellsPerUnit, kFenceHoleDuty);
  return buf;
}

}  // namespace wallsync::render
