// The renderable scene: meshes, placed instances with deterministic motion,
// lights and planar mirrors, in room coordinates (metres, +y up).
//
// Animation is a pure function of scene_time (seconds, from FrameStart), so
// every node computes the same model matrices for a frame. Instances keep
// `first_primitive_id` unique across the scene (assign_primitive_ids), which
// ID images and the CPU oracles rely on. build_scene() turns a validated
// SceneConfig into a Scene: the named built-in scene, or an OBJ model.
// Thread safety: plain values; functions are reentrant.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "config/config.h"
#include "config/result.h"
#include "render/mesh.h"

namespace wallsync::render {

struct Light {
  config::LightKind kind = config::LightKind::kPoint;
  glm::vec3 position{0.0f, 4.0f, 2.0f};    // point lights
  glm::vec3 direction{0.0f, -1.0f, 0.0f};  // directional: the way light travels (unit)
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
  bool casts_shadows = true;
};

// True when the light adds nothing to any pixel: its colour times intensity,
// what the shaders get, is zero. Such a light gets no passes.
bool light_is_dark(const Light& light);

// A rectangle; its front side faces `normal`. Drawn as a surface by the
// shading passes; the stencil reflection passes (issue 6) draw through it.
struct Mirror {
  glm::vec3 center{0.0f};
  glm::vec3 normal{0.0f, 0.0f, 1.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float width = 1.0f;
  float height = 1.0f;
};

// The plane (unit normal, d) of the mirror's front: dot(plane, (p, 1)) > 0 in
// front of it. Only an eye in front sees a reflection; edge-on sees none.
glm::vec4 mirror_plane(const Mirror& mirror);

// Model(t) = translate(orbit(t) + bob(t)) · base · rotate(spin(t)).
struct Motion {
  glm::vec3 spin_axis{0.0f, 1.0f, 0.0f};
  float spin_rad_per_s = 0.0f;
  glm::vec3 orbit_center{0.0f};           // orbit about +y through this point
  float orbit_rad_per_s = 0.0f;
  glm::vec3 bob_amplitude_m{0.0f};
  float bob_hz = 0.0f;
};

struct Aabb {
  glm::vec3 min{0.0f};
  glm::vec3 max{0.0f};
};

struct Scene {
  std::string name;
  std::vector<Mesh> meshes;
  std::vector<MeshInstance> instances;  // `model` is the placement at scene_time 0
  std::vector<Motion> motions;          // one per instance
  std::vector<Light> lights;
  std::vector<Mirror> mirrors;
  int mirror_depth = 1;
  glm::vec3 ambient{0.12f};
  glm::vec3 clear_color{0.05f, 0.06f, 0.10f};

  // Adds an instance of `mesh` (index), static unless `motion` says otherwise.
  std::size_t add_instance(std::uint32_t mesh, const glm::mat4& model, const Material& material,
                           const Motion& motion = {});
  glm::mat4 model_at(std::size_t instance, double scene_time_s) const;
};

// Model-space bounds of a mesh (empty meshes give a zero box at the origin).
Aabb mesh_bounds(const Mesh& mesh);
// World-space box enclosing `local` transformed by `model`.
Aabb transform_bounds(const Aabb& local, const glm::mat4& model);
// Renumbers first_primitive_id so ids are unique and dense, starting at 1.
void assign_primitive_ids(Scene& scene);
// Scales every position (geometry, lights, mirrors, orbits) by `factor` about the origin.
void scale_scene(Scene& scene, float factor);

// The scene a config asks for: scene.model_path (OBJ; the loader resolved it
// against the config file's folder) when set, else the built-in scene named by scene.builtin.
// Config lights and mirrors replace the scene's own when the config has any.
Result<Scene> build_scene(const config::Config& config);

}  // namespace wallsync::render
