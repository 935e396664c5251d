// The full stencil pipeline as a PassGraph: shadow volumes, shadow-map
// fallback, multi-light additive shading and stencil-masked planar mirrors,
// each pass declared with what it reads and writes and when it is needed.
//
//   clear                                  writes colour, depth, stencil, ids
//   ambient                                reads depth; writes colour, depth, ids
//   per light i that is not dark (colour × intensity zero: it adds nothing):
//     shadow_map.i     needed: light i casts and has fallback casters whose shadows reach the view
//     shadow_volume.i  needed: light i casts and has volume casters whose shadows reach the view
//     lit.i            reads depth, stencil (and the map); adds light i where stencil == 0
//   mirror_backs     needed: mirror_depth > 0 and a mirror in the frustum is seen from
//                    behind; draws those backs as plain surfaces (run_mirror_back_pass),
//                    as the mirrors pass does for every mirror when mirror_depth is 0
//                    (and, inside reflections, for the backs seen there and, in the
//                    deepest, the fronts: mirror_pass.h)
//   mirrors          needed: a mirror is in the view's frustum and either mirror_depth
//                    is 0 (plain surfaces, backs too) or one of them faces the eye
//
// Casters: an instance with casts_shadows whose mesh is a closed 2-manifold
// (mesh_topology.h) and not alpha-tested gets stencil volumes; every other
// casting instance goes through the light's shadow map, so every scene
// renders. Per view and light, z-pass is used only where z_pass_safe proves
// it (the near-plane rectangle outside every volume), z-fail otherwise; the
// choice and the volume pass's samples passed (occlusion query) are recorded.
// Stencil bits: with a mirror in view that faces the eye (and mirror_depth >
// 0), bits 6-7 hold the mirror level and bits 0-5 the shadow counts (write
// masks keep them apart); otherwise all 8 bits count.
// force_all_passes runs every pass, dark lights' and mirrors' included.
// The graph's passes call back into the pipeline: it must outlive the graph.
// Requires: a current GL context (the renderer's) for create() and rendering.
// Thread safety: none (one GL thread).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "config/result.h"
#include "render/lit_pass.h"
#include "render/mesh_topology.h"
#include "render/mirror_pass.h"
#include "render/pass_graph.h"
#include "render/shadow_map_pass.h"
#include "render/shadow_volume_pass.h"

namespace wallsync::render {

// A resource bit beside pass_graph.h's attachments: the lights' shadow maps.
inline constexpr std::uint32_t kShadowMaps = 1u << 8;

enum class VolumeChoice { kAuto, kZFail, kZPass };

struct StencilOptions {
  VolumeChoice volume_method = VolumeChoice::kAuto;  // force one method (tests, benchmarks)
  bool force_all_passes =
      false;  // ignore the `needed` predicates and reflect every mirror (the culling benchmark)
  bool capture = false;       // read depth and stencil back after every volume pass
  bool count_samples = true;  // occlusion queries around volume and lit passes
  int shadow_map_size = 1024;
};

enum class CasterPath : std::uint8_t { kNone, kVolume, kShadowMap };

// One light in one view (and mirror level) of one frame.
struct LightPassRecord {
  std::string view;
  int eye = 0;
  std::size_t light = 0;
  int mirror_level = 0;
  bool volume_pass = false;  // false: culled, or the light has no volume casters
  VolumeMethod method = VolumeMethod::kZFail;
  std::uint64_t volume_samples = 0;  // samples that passed the depth test in the volume pass
  std::uint64_t lit_samples = 0;     // pixels the lit pass shaded
};

// Depth and stencil of the view's rectangle right after a volume pass.
struct StencilCapture {
  std::string view;
  int eye = 0;
  std::size_t light = 0;
  int mirror_level = 0;
  VolumeMethod method = VolumeMethod::kZFail;
  std::uint32_t count_mask = 0xFF;
  int width = 0;
  int height = 0;
  std::vector<float> depth;           // top row first, window depth
  std::vector<std::uint8_t> stencil;  // top row first
  std::vector<std::uint32_t> ids;     // top row first; empty without an ID attachment
  // 1 where (stencil & count_mask) != 0: in this light's shadow.
  std::vector<std::uint8_t> shadow_mask() const;
};

class StencilPipeline {
 public:
  static Result<std::unique_ptr<StencilPipeline>> create(const Scene& scene,
                                                         const StencilOptions& options = {});
  ~StencilPipeline();
  StencilPipeline(const StencilPipeline&) = delete;
  StencilPipeline& operator=(const StencilPipeline&) = delete;

  // The pass list described above.
  PassGraph graph();

  CasterPath caster_path(std::size_t instance) const { return paths_.at(instance); }
  // Per mesh: empty when it can have volumes, else why not (one line).
  const std::vector<std::string>& mesh_problems() const { return mesh_problems_; }
  StencilOptions& options() { return options_; }

  // Records since the last call, with their query results.
  std::vector<LightPassRecord> take_records();
  std::vector<StencilCapture> take_captures();

 private:
  struct LightFrame {
    bool casts = false;
    ShadowLight light;
    std::vector<CasterBounds> volume_bounds;
    VolumeBuffer volumes;
    std::vector<std::size_t> map_casters;
    std::vector<CasterBounds> map_bounds;
    ShadowMap map;
    bool map_ready = false;
  };
  struct PendingRecord {
    LightPassRecord record;
    GLuint volume_query = 0;
    GLuint lit_query = 0;
  };
  StencilPipeline() = default;

  void prepare(const FrameState& frame);
  bool volume_needed(const PassContext& ctx, std::size_t light);
  bool map_needed(const PassContext& ctx, std::size_t light);
  // False for a dark light (scene.h light_is_dark) unless every pass is forced.
  bool light_on(std::size_t light) const;
  // A visible mirror faces the eye and mirror_depth > 0: stencil bits 6-7 hold levels.
  bool reflects(const PassContext& ctx) const;
  bool mirrors_needed(const PassContext& ctx) const;
  // A visible mirror is seen from behind while the mirrors pass reflects.
  bool mirror_backs_needed(const PassContext& ctx) const;
  void run_ambient(const PassContext& ctx);
  void run_shadow_map(const PassContext& ctx, std::size_t light);
  void run_volume(const PassContext& ctx, std::size_t light, const Reflection& reflection);
  void run_lit(const PassContext& ctx, std::size_t light, const Reflection& reflection,
               bool volume_ran);
  // The reflected scene inside mirror level reflection.level (MirrorPass calls it).
  void draw_reflected(const PassContext& ctx, const Reflection& reflection);
  GLuint next_query();
  // This view's record of `light` at mirror `level` (made on first use).
  std::size_t record_for(const PassContext& ctx, std::size_t light, int level);
  void capture(const PassContext& ctx, std::size_t light, const Reflection& reflection,
               VolumeMethod method, std::uint32_t count_mask);

  StencilOptions options_;
  const Scene* scene_ = nullptr;
  std::vector<MeshTopology> topologies_;
  std::vector<std::string> mesh_problems_;
  std::vector<CasterPath> paths_;
  LitProgram lit_;
  VolumeProgram volume_program_;
  std::unique_ptr<MirrorPass> mirrors_;
  std::vector<LightFrame> lights_;
  // The frame the per-light data was built for.
  double frame_time_s_ = -1.0;
  std::vector<glm::mat4> frame_models_;
  bool have_frame_ = false;
  // Per view (reset by the ambient pass).
  static constexpr std::size_t kNoRecord = static_cast<std::size_t>(-1);
  ScissorRect dirty_;  // where the counts may be non-zero
  std::vector<std::uint8_t> view_volume_ran_;
  std::vector<std::uint8_t> view_map_used_;
  std::vector<std::size_t> view_record_;
  std::vector<PendingRecord> pending_;
  std::vector<GLuint> query_pool_;
  std::size_t queries_used_ = 0;
  std::vector<StencilCapture> captures_;
};

}  // namespace wallsync::render
