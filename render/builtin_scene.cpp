#include "render/builtin_scene.h"

#include <glm/gtc/matrix_transform.hpp>

#include "render/primitives.h"

namespace wallsync::render {
namespace {

glm::mat4 at(glm::vec3 p) { return glm::translate(glm::mat4(1.0f), p); }

Material material(glm::vec3 diffuse, float shininess = 32.0f, glm::vec3 specular = glm::vec3(0.3f)) {
  return Material{diffuse, specular, shininess};
}

Scene make_courtyard() {
  Scene s;
  s.name = "courtyard";
  s.meshes.push_back(make_plane("ground", 30.0f));                     // 0
  s.meshes.push_back(make_box("cube", glm::vec3(1.0f)));               // 1
  s.meshes.push_back(make_box("tower", glm::vec3(0.6f, 1.8f, 0.6f)));  // 2
  s.meshes.push_back(make_torus("torus", 0.5f, 0.15f, 48, 24));        // 3
  s.meshes.push_back(make_sphere("sphere", 1.0f, 40, 20));             // 4
  s.meshes.push_back(make_box("pillar", glm::vec3(0.5f, 2.5f, 0.5f))); // 5

  s.add_instance(0, glm::mat4(1.0f), material({0.55f, 0.55f, 0.5f}, 8.0f, glm::vec3(0.05f)));
  s.add_instance(1, at({-1.2f, 0.5f, -1.5f}) * glm::rotate(glm::mat4(1.0f), 0.4f, {0, 1, 0}),
                 material({0.8f, 0.25f, 0.2f}));
  Motion orbit;
  orbit.orbit_center = {0.0f, 0.0f, -2.5f};
  orbit.orbit_rad_per_s = 0.3f;
  s.add_instance(2, at({1.8f, 0.9f, -3.0f}), material({0.25f, 0.6f, 0.3f}), orbit);
  Motion spin;
  spin.spin_axis = {1.0f, 0.0f, 0.0f};
  spin.spin_rad_per_s = 0.8f;
  s.add_instance(3, at({0.3f, 1.3f, -1.0f}), material({0.9f, 0.7f, 0.2f}, 64.0f), spin);
  Motion bob;
  bob.bob_amplitude_m = {0.0f, 0.3f, 0.0f};
  bob.bob_hz = 0.25f;
  s.add_instance(4, at({1.0f, 0.7f, -0.8f}) * glm::scale(glm::mat4(1.0f), glm::vec3(0.4f)),
                 material({0.2f, 0.4f, 0.9f}, 96.0f, glm::vec3(0.6f)), bob);
  s.add_instance(4, at({-0.4f, 1.6f, 0.6f}) * glm::scale(glm::mat4(1.0f), glm::vec3(0.2f)),
                 material({0.9f, 0.9f, 0.9f}, 64.0f));
  s.add_instance(5, at({-3.0f, 1.25f, 0.5f}), material({0.6f, 0.5f, 0.7f}));
  s.add_instance(5, at({3.0f, 1.25f, -0.5f}), material({0.7f, 0.6f, 0.4f}));

  s.lights.push_back(Light{config::LightKind::kPoint, {2.5f, 5.0f, 2.0f}, {0, -1, 0}, glm::vec3(1.0f),
                           1.0f, true});
  s.mirrors.push_back(Mirror{{-2.2f, 1.2f, -2.5f}, glm::normalize(glm::vec3(0.5f, 0.0f, 1.0f)),
                             {0.0f, 1.0f, 0.0f}, 1.4f, 2.0f});
  assign_primitive_ids(s);
  return s;
}

Scene make_empty() {
  Scene s;
  s.name = "empty";
  s.lights.push_back(Light{});
  return s;
}

}  // namespace

Result<Scene> make_builtin_scene(const std::string& name) {
  if (name == "courtyard") return make_courtyard();
  if (name == "empty") return make_empty();
  std::string known;
  for (const std::string& n : config::builtin_scene_names())
    known += (known.empty() ? "" : ", ") + n;
  return make_error(ErrorCode::kInvalidInput,
                    "unknown built-in scene '" + name + "', expected one of: " + known);
}

}  // namespace wallsync::render
