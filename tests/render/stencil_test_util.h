// Scenes, views and oracle comparisons shared by the stencil-pipeline GL tests.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "config/config.h"
#include "render/raycast_shadows.h"
#include "render/scene.h"
#include "render/stencil_pipeline.h"
#include "render/wall_renderer.h"

namespace wallsync::render::testing {

// A one-tile wall whose screen sits 1 m in front of `eye`, looking at `target`,
// `fov_deg` wide.
config::Config look_at_config(const glm::dvec3& eye, const glm::dvec3& target, double fov_deg,
                              std::uint32_t width, std::uint32_t height);

// A ground plane (a receiver only: it casts nothing) and no lights.
Scene ground_scene(float size = 20.0f);
void add_box(Scene& s, glm::vec3 center, glm::vec3 size, bool casts = true);
void add_sphere(Scene& s, glm::vec3 center, float radius);
void add_point_light(Scene& s, glm::vec3 position, float intensity = 0.8f);
void add_directional_light(Scene& s, glm::vec3 direction, float intensity = 0.8f);

// A renderer with the stencil pipeline installed as its pass graph.
struct StencilRig {
  std::unique_ptr<WallRenderer> renderer;
  std::unique_ptr<StencilPipeline> pipeline;
};
StencilRig make_rig(const config::Config& config, Scene scene, StencilOptions options = {},
                    bool with_ids = true);

struct MaskAgreement {
  long surface = 0;  // pixels that show a surface (inside the region compared)
  long edges = 0;    // of those, on an oracle shadow edge: not compared
  long compared = 0;
  long agree = 0;
  long shadowed = 0;             // compared pixels the oracle says are in shadow
  long gl_only = 0;              // compared pixels only the stencil says are in shadow
  long oracle_only = 0;          // compared pixels only the oracle says are in shadow
  long disagree_on_casters = 0;  // disagreements on caster surfaces (the rest: receivers)
  double fraction() const { return compared == 0 ? 0.0 : double(agree) / double(compared); }
};

// Compares the capture's shadow mask with the ray-cast oracle for its light.
// `view`: the view matrix the capture's depth was drawn with (for a mirror
// level: view * reflection). Only pixels with region[i] != 0 count (null: all).
// Casters: the instances whose path is kVolume (the stencil volumes' casters).
MaskAgreement compare_with_oracle(const StencilCapture& capture, const StencilPipeline& pipeline,
                                  const Scene& scene, double scene_time_s, const glm::mat4& view,
                                  const glm::mat4& projection,
                                  const std::vector<std::uint8_t>* region = nullptr,
                                  bool all_casters = false, const RayCastOptions& options = {});

// The first capture of `light` at mirror `level` (aborts the test if none).
const StencilCapture* find_capture(const std::vector<StencilCapture>& captures, std::size_t light,
                                   int level = 0);

}  // namespace wallsync::render::testing
