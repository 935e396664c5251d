// Stencil-masked planar mirrors, recursive to the scene's mirror_depth.
//
// For each mirror seen from its front at level L-1 (0: the main view):
//   1. mark its visible pixels: stencil level bits (6-7) := L where the level
//      is L-1 and the mirror passes the depth test;
//   2. reset depth there to the far plane (the reflected world is drawn anew);
//   3. draw the reflected scene only where the level is L: world reflected
//      in the mirror's plane (reflected lights and shadows included, drawn by
//      the pipeline's callback), winding flipped with glFrontFace, and
//      gl_ClipDistance[0] cutting away what lies behind the mirror;
//   4. draw the mirrors seen from behind in that reflection as the plain
//      surfaces they are in the main view (shading_pass.h), at every
//      level, the last too: a back reflects nothing, but hides what is beyond;
//      in the last level, the mirrors seen from the front as well (no level
//      is left to reflect in them: README's "a mirror seen in a mirror is
//      plain" at mirror_depth 1);
//   5. recurse into the mirrors seen in that reflection, to mirror_depth;
//   6. blend the mirror surface on top, writing its depth and id, and put the
//      level bits back to L-1.
// The low six stencil bits belong to the shadow counts; every stencil write
// here is masked to the level bits, so the two never disturb each other.
// At most three levels fit the two level bits; deeper configs are clamped.
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <cstdint>
#include <functional>

#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "config/result.h"
#include "render/lit_pass.h"
#include "render/pass_graph.h"
#include "render/shader_program.h"

namespace wallsync::render {

inline constexpr std::uint32_t kMirrorLevelShift = 6;
inline constexpr std::uint32_t kMirrorLevelMask = 0xC0;
inline constexpr std::uint32_t kMirrorCountMask = 0x3F;
inline constexpr int kMaxMirrorLevels = 3;

// Reflection of points across the plane through `center` with unit `normal`.
glm::mat4 reflection_matrix(const glm::vec3& center, const glm::vec3& normal);

// Draws the scene reflected by `reflection` where the stencil level equals reflection.level.
using ReflectedSceneDrawer = std::function<void(const PassContext&, const Reflection&)>;

class MirrorPass {
 public:
  static Result<MirrorPass> create();
  // Requires: the scene's own lighting of the main view is finished.
  // `every_mirror`: also reflect mirrors outside the frustum (what a renderer
  // without culling does; for measuring the saving).
  void run(const PassContext& ctx, const ReflectedSceneDrawer& draw_scene,
           bool every_mirror = false) const;
  // How many mirror reflections the last run() drew (all levels).
  int reflections_drawn() const { return drawn_; }

 private:
  void draw_level(const PassContext& ctx, const Reflection& parent, int levels_left,
                  const ReflectedSceneDrawer& draw_scene, bool every_mirror) const;
  void draw_quad(const PassContext& ctx, const glm::mat4& model, const Reflection& clip,
                 glm::vec4 color, std::uint32_t id) const;
  ShaderProgram flat_;
  mutable int drawn_ = 0;
};

}  // namespace wallsync::render
