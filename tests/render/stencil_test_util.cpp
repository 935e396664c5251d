#include "tests/render/stencil_test_util.h"

#include <cmath>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "render/primitives.h"
#include "render/raycast_shadows.h"
#include "tests/render/test_configs.h"

namespace wallsync::render::testing {

config::Config look_at_config(const glm::dvec3& eye, const glm::dvec3& target, double fov_deg,
                              std::uint32_t width, std::uint32_t height) {
  const glm::dvec3 dir = glm::normalize(target - eye);
  const glm::dvec3 world_up = std::abs(dir.y) > 0.99 ? glm::dvec3(0, 0, -1) : glm::dvec3(0, 1, 0);
  const glm::dvec3 right = glm::normalize(glm::cross(dir, world_up));
  const glm::dvec3 up = glm::cross(right, dir);
  const double hw = std::tan(fov_deg * 0.5 * 3.14159265358979323846 / 180.0);
  const double hh = hw * double(height) / double(width);
  const glm::dvec3 c = eye + dir;
  config::Config cfg = one_tile_config(c - right * hw - up * hh, c + right * hw - up * hh,
                                       c - right * hw + up * hh, eye, width, height);
  return cfg;
}

Scene ground_scene(float size) {
  Scene s;
  s.name = "test";
  s.meshes.push_back(make_plane("ground", size));
  s.add_instance(0, glm::mat4(1.0f), Material{glm::vec3(0.7f), glm::vec3(0.0f), 8.0f});
  s.instances.back().casts_shadows = false;
  s.mirror_depth = 1;
  assign_primitive_ids(s);
  return s;
}

void add_box(Scene& s, glm::vec3 center, glm::vec3 size, bool casts) {
  s.meshes.push_back(make_box("box", size));
  s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1),
                 glm::translate(glm::mat4(1.0f), center),
                 Material{glm::vec3(0.8f, 0.3f, 0.2f), glm::vec3(0.2f), 16.0f});
  s.instances.back().casts_shadows = casts;
  assign_primitive_ids(s);
}

void add_sphere(Scene& s, glm::vec3 center, float radius) {
  s.meshes.push_back(make_sphere("sphere", radius, 24, 12));
  s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1),
                 glm::translate(glm::mat4(1.0f), center),
                 Material{glm::vec3(0.2f, 0.4f, 0.9f), glm::vec3(0.3f), 32.0f});
  assign_primitive_ids(s);
}

void add_point_light(Scene& s, glm::vec3 position, float intensity) {
  s.lights.push_back(
      Light{config::LightKind::kPoint, position, {0, -1, 0}, glm::vec3(1.0f), intensity, true});
}

void add_directional_light(Scene& s, glm::vec3 direction, float intensity) {
  s.lights.push_back(Light{config::LightKind::kDirectional,
                           {0, 0, 0},
                           glm::normalize(direction),
                           glm::vec3(1.0f),
                           intensity,
                           true});
}

StencilRig make_rig(const config::Config& config, Scene scene, StencilOptions options,
                    bool with_ids) {
  StencilRig rig;
  Result<std::unique_ptr<WallRenderer>> r = WallRenderer::create(
      config, std::move(scene), {}, {config::ContextKind::kHeadless, with_ids, false});
  if (!r) {
    ADD_FAILURE() << r.error().to_string();
    return rig;
  }
  rig.renderer = std::move(r).value();
  rig.renderer->context().make_current();
  Result<std::unique_ptr<StencilPipeline>> p =
      StencilPipeline::create(rig.renderer->scene(), options);
  if (!p) {
    ADD_FAILURE() << p.error().to_string();
    rig.renderer.reset();
    return rig;
  }
  rig.pipeline = std::move(p).value();
  rig.renderer->pass_graph() = rig.pipeline->graph();
  return rig;
}

MaskAgreement compare_with_oracle(const StencilCapture& capture, const StencilPipeline& pipeline,
                                  const Scene& scene, double scene_time_s, const glm::mat4& view,
                                  const glm::mat4& projection,
                                  const std::vector<std::uint8_t>* region, bool all_casters,
                                  const RayCastOptions& options) {
  std::vector<MeshInstance> placed = scene.instances;
  std::vector<std::uint8_t> include(placed.size(), 0);
  for (std::size_t i = 0; i < placed.size(); ++i) {
    placed[i].model = scene.model_at(i, scene_time_s);
    include[i] =
        placed[i].casts_shadows && (all_casters || pipeline.caster_path(i) == CasterPath::kVolume);
  }
  const ShadowCasters casters(scene.meshes, placed, include);
  const Light& l = scene.lights.at(capture.light);
  const ShadowLight light = l.kind == config::LightKind::kDirectional
                                ? ShadowLight::directional(glm::dvec3(l.direction))
                                : ShadowLight::point(glm::dvec3(l.position));
  const ShadowOracleImage oracle = raycast_shadows(
      capture.depth, capture.width, capture.height, glm::dmat4(view), glm::dmat4(projection),
      {light}, casters, options, capture.ids.empty() ? nullptr : &capture.ids);
  const std::vector<std::uint8_t> mask = capture.shadow_mask();
  MaskAgreement a;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (!oracle.surface[i] || (region != nullptr && !(*region)[i])) continue;
    ++a.surface;
    if (oracle.lights[0].edge[i]) {
      ++a.edges;
      continue;
    }
    ++a.compared;
    a.shadowed += oracle.lights[0].in_shadow[i];
    const bool o = oracle.lights[0].in_shadow[i] != 0, g = mask[i] != 0;
    a.agree += o == g ? 1 : 0;
    a.gl_only += g && !o ? 1 : 0;
    a.oracle_only += o && !g ? 1 : 0;
    if (o != g && !capture.ids.empty()) {
      const std::uint32_t id = capture.ids[i];
      for (std::size_t k = 0; k < placed.size(); ++k) {
        const auto tris =
            static_cast<std::uint32_t>(scene.meshes[placed[k].mesh].indices.size() / 3);
        if (id >= placed[k].first_primitive_id && id < placed[k].first_primitive_id + tris &&
            placed[k].casts_shadows)
          ++a.disagree_on_casters;
      }
    }
  }
  return a;
}

const StencilCapture* find_capture(const std::vector<StencilCapture>& captures, std::size_t light,
                                   int level) {
  for (const StencilCapture& c : captures)
    if (c.light == light && c.mirror_level == level) return &c;
  ADD_FAILURE() << "no capture of light " << light << " at mirror level " << level;
  return nullptr;
}

}  // namespace wallsync::render::testing
