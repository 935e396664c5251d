// Passes declared with what they read and write, planned per view.
//
// A pass is a named function that sets every piece of GL state it relies on
// (framebuffer, viewport, scissor, depth, stencil, blend, cull, masks), so
// passes can be added, dropped or reordered without leaking state (STYLE.md
// point 8). Each declares the attachments it reads and writes and a
// `needed` predicate on the view (e.g. "a mirror is in this frustum").
// plan() walks the list backwards from the view's outputs (colour and ids)
// and keeps a pass only when it is needed and writes something a later kept
// pass reads or that is an output; what nothing needs is left out.
// Thread safety: a PassGraph is immutable once built; plan() is const.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>

#include "render/culling.h"
#include "render/framebuffer.h"
#include "render/scene.h"
#include "render/scene_gpu.h"
#include "render/view_setup.h"

namespace wallsync::render {

// Attachments (and other per-view state) passes read and write; a bit set.
enum PassResource : std::uint32_t {
  kColor = 1u << 0,
  kDepth = 1u << 1,
  kStencil = 1u << 2,
  kIds = 1u << 3,
};

// Per frame, shared by every view: instance placement at scene_time.
struct FrameState {
  const Scene* scene = nullptr;
  double scene_time_s = 0.0;
  std::vector<glm::mat4> models;      // per instance
  std::vector<Aabb> world_bounds;     // per instance
};

// Per view: what survived culling.
struct ViewState {
  ViewSetup setup;
  Frustum frustum;
  glm::mat4 view_projection{1.0f};
  std::vector<std::uint8_t> instance_visible;  // per instance
  std::vector<std::uint8_t> mirror_visible;    // per scene mirror
  std::vector<std::uint8_t> mirror_facing;     // per scene mirror: the eye sees its front
  int instances_visible = 0;
  int mirrors_visible = 0;
  // Visible mirrors whose front faces the eye: only they reflect anything.
  int mirrors_facing = 0;
};

struct PassContext {
  const FrameState& frame;
  const ViewState& view;
  const Framebuffer& target;
  const SceneGpu& gpu;
};

struct PassDecl {
  std::string name;
  std::uint32_t reads = 0;
  std::uint32_t writes = 0;
  std::function<bool(const PassContext&)> needed;  // empty: always
  std::function<void(const PassContext&)> run;
};

class PassGraph {
 public:
  void add(PassDecl pass) { passes_.push_back(std::move(pass)); }
  const std::vector<PassDecl>& passes() const { return passes_; }
  // The passes to run for this view, in order.
  std::vector<const PassDecl*> plan(const PassContext& ctx,
                                    std::uint32_t outputs = kColor | kIds) const;

 private:
  std::vector<PassDecl> passes_;
};

// Culls the scene against one view.
ViewState make_view_state(const FrameState& frame, const ViewSetup& setup);
FrameState make_frame_state(const Scene& scene, double scene_time_s);

}  // namespace wallsync::render
