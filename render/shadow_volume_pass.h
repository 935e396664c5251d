// The stencil shadow-volume pass of one light: robust z-fail ("Carmack's
// reverse") with light and dark caps, or z-pass where the CPU proved it safe.
//
// Volumes come from shadow_volume_geometry.h (homogeneous world-space
// triangles, w = 0 at infinity). The pass draws them with the view's finite
// projection and GL_DEPTH_CLAMP, so the dark cap at infinity lands at depth 1
// instead of being clipped; colour and depth writes are off; both faces are
// drawn in one pass with glStencilOpSeparate (INCR_WRAP / DECR_WRAP), so any
// count, even past 255 overlapping volumes, nets out right modulo the
// stencil bits in `count_mask`. A small polygon offset pushes the caps
// behind the caster's own faces (the light cap coincides with the lit ones);
// the sides get none, so unlit faces beside a silhouette stay inside.
// An occlusion query counts the samples that passed the depth test.
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <cstdint>
#include <vector>

#include <epoxy/gl.h>

#include "config/result.h"
#include "render/lit_pass.h"
#include "render/shader_program.h"
#include "render/shadow_volume_geometry.h"

namespace wallsync::render {

// Every volume of one light for one frame, caps and sides in separate index
// ranges (z-pass draws only the sides).
class VolumeBuffer {
 public:
  VolumeBuffer() = default;
  ~VolumeBuffer();
  VolumeBuffer(VolumeBuffer&& other) noexcept;
  VolumeBuffer& operator=(VolumeBuffer&& other) noexcept;
  VolumeBuffer(const VolumeBuffer&) = delete;
  VolumeBuffer& operator=(const VolumeBuffer&) = delete;

  void upload(const std::vector<ShadowVolume>& volumes);
  void draw_sides() const;
  void draw_caps() const;
  std::size_t cap_triangles() const { return cap_indices_ / 3; }
  std::size_t side_triangles() const { return side_indices_ / 3; }
  bool empty() const { return cap_indices_ + side_indices_ == 0; }

 private:
  void release();
  GLuint vao_ = 0, vertices_ = 0, indices_ = 0;
  std::size_t cap_indices_ = 0, side_indices_ = 0;
};

class VolumeProgram {
 public:
  static Result<VolumeProgram> create();
  const ShaderProgram& program() const { return program_; }

 private:
  ShaderProgram program_;
};

enum class VolumeMethod { kZFail, kZPass };

struct VolumePassDesc {
  VolumeMethod method = VolumeMethod::kZFail;
  // Target window coordinates. The count bits are cleared and counted only
  // here: the light's shadow bounds united with whatever the previous light
  // left non-zero, so every count outside is already zero.
  ScissorRect scissor;
  std::uint32_t count_mask = 0xFF;  // stencil bits holding the counts
  StencilGate gate;                 // where the volume may count (mirror levels), or disabled
  GLuint samples_query = 0;         // GL_SAMPLES_PASSED around the draw; 0: none
};

// Clears the count bits inside the scissor and counts the volumes into them.
// Returns whether anything was drawn (and so whether the query holds a result).
bool run_volume_pass(const PassContext& ctx, const VolumeProgram& program,
                     const VolumeBuffer& volumes, const Reflection& reflection,
                     const VolumePassDesc& desc);

// The scissor of `light`'s shadows in the target (the view's viewport offset
// applied, clipped to the viewport).
ScissorRect volume_scissor(const ViewState& view, const ShadowLight& light,
                           const std::vector<CasterBounds>& casters);

}  // namespace wallsync::render
