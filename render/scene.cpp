#include "render/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "render/builtin_scene.h"
#include "render/obj_loader.h"

namespace wallsync::render {

bool light_is_dark(const Light& light) { return light.color * light.intensity == glm::vec3(0.0f); }

glm::vec4 mirror_plane(const Mirror& mirror) {
  const glm::vec3 n = glm::normalize(mirror.normal);
  return {n, -glm::dot(n, mirror.center)};
}

std::size_t Scene::add_instance(std::uint32_t mesh, const glm::mat4& model,
                                const Material& material, const Motion& motion) {
  MeshInstance inst;
  inst.mesh = mesh;
  inst.model = model;
  inst.material = material;
  instances.push_back(inst);
  motions.push_back(motion);
  return instances.size() - 1;
}

glm::mat4 Scene::model_at(std::size_t instance, double scene_time_s) const {
  const MeshInstance& inst = instances.at(instance);
  const Motion& m = motions.at(instance);
  // Angles are reduced in double first: float sin() of a large time loses the phase.
  const auto angle = [&](float rate) {
    return static_cast<float>(std::fmod(double(rate) * scene_time_s, 2.0 * M_PI));
  };
  glm::mat4 out = inst.model;
  if (m.spin_rad_per_s != 0.0f) out = out * glm::rotate(glm::mat4(1.0f), angle(m.spin_rad_per_s), m.spin_axis);
  glm::vec3 shift{0.0f};
  if (m.orbit_rad_per_s != 0.0f) {
    const glm::vec3 p = glm::vec3(inst.model[3]) - m.orbit_center;
    const glm::mat4 r = glm::rotate(glm::mat4(1.0f), angle(m.orbit_rad_per_s), glm::vec3(0, 1, 0));
    shift += glm::vec3(r * glm::vec4(p, 0.0f)) - p;
  }
  if (m.bob_hz != 0.0f) {
    shift += m.bob_amplitude_m *
             std::sin(static_cast<float>(std::fmod(double(m.bob_hz) * scene_time_s, 1.0) * 2.0 * M_PI));
  }
  return glm::translate(glm::mat4(1.0f), shift) * out;
}

Aabb mesh_bounds(const Mesh& mesh) {
  if (mesh.positions.empty()) return {};
  Aabb b{glm::vec3(std::numeric_limits<float>::max()), glm::vec3(std::numeric_limits<float>::lowest())};
  for (const glm::vec3& p : mesh.positions) {
    b.min = glm::min(b.min, p);
    b.max = glm::max(b.max, p);
  }
  return b;
}

Aabb transform_bounds(const Aabb& local, const glm::mat4& model) {
  Aabb out{glm::vec3(std::numeric_limits<float>::max()), glm::vec3(std::numeric_limits<float>::lowest())};
  for (int i = 0; i < 8; ++i) {
    const glm::vec3 corner{(i & 1) ? local.max.x : local.min.x, (i & 2) ? local.max.y : local.min.y,
                           (i & 4) ? local.max.z : local.min.z};
    const glm::vec3 w = glm::vec3(model * glm::vec4(corner, 1.0f));
    out.min = glm::min(out.min, w);
    out.max = glm::max(out.max, w);
  }
  return out;
}

void assign_primitive_ids(Scene& scene) {
  std::uint32_t next = 1;
  for (MeshInstance& inst : scene.instances) {
    inst.first_primitive_id = next;
    next += static_cast<std::uint32_t>(scene.meshes.at(inst.mesh).indices.size() / 3);
  }
}

void scale_scene(Scene& scene, float factor) {
  const glm::mat4 s = glm::scale(glm::mat4(1.0f), glm::vec3(factor));
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    scene.instances[i].model = s * scene.instances[i].model;
    scene.motions[i].orbit_center *= factor;
    scene.motions[i].bob_amplitude_m *= factor;
  }
  for (Light& l : scene.lights) l.position *= factor;
  for (Mirror& m : scene.mirrors) {
    m.center *= factor;
    m.width *= factor;
    m.height *= factor;
  }
}

Result<Scene> build_scene(const config::Config& config) {
  const config::SceneConfig& sc = config.scene;
  Scene scene;
  if (!sc.model_path.empty()) {
    // The loader has already made the path relative to the config file's folder.
    Result<Scene> loaded = load_obj_scene(sc.model_path);
    if (!loaded) return loaded.error();
    scene = std::move(loaded).value();
  } else {
    Result<Scene> builtin = make_builtin_scene(sc.builtin);
    if (!builtin) return builtin.error();
    scene = std::move(builtin).value();
  }
  if (!sc.lights.empty()) {
    scene.lights.clear();
    for (const config::LightConfig& lc : sc.lights) {
      Light l;
      l.kind = lc.kind;
      l.position = glm::vec3(lc.position_m);
      l.direction = glm::normalize(glm::vec3(lc.direction));
      l.color = glm::vec3(lc.color);
      l.intensity = static_cast<float>(lc.intensity);
      l.casts_shadows = lc.casts_shadows;
      scene.lights.push_back(l);
    }
  }
  if (!sc.mirrors.empty()) {
    scene.mirrors.clear();
    for (const config::MirrorConfig& mc : sc.mirrors) {
      scene.mirrors.push_back({glm::vec3(mc.center_m), glm::normalize(glm::vec3(mc.normal)),
                               glm::normalize(glm::vec3(mc.up)), static_cast<float>(mc.width_m),
                               static_cast<float>(mc.height_m)});
    }
  }
  scene.mirror_depth = sc.mirror_depth;
  if (sc.scale != 1.0) scale_scene(scene, static_cast<float>(sc.scale));
  assign_primitive_ids(scene);
  return scene;
}

}  // namespace wallsync::render
