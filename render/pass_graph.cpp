#include "render/pass_graph.h"

#include <algorithm>

#include <glm/geometric.hpp>

namespace wallsync::render {

std::vector<const PassDecl*> PassGraph::plan(const PassContext& ctx, std::uint32_t outputs) const {
  std::vector<const PassDecl*> kept;
  std::uint32_t live = outputs;
  for (auto it = passes_.rbegin(); it != passes_.rend(); ++it) {
    if ((it->writes & live) == 0) continue;
    if (it->needed && !it->needed(ctx)) continue;
    kept.push_back(&*it);
    live |= it->reads;
  }
  std::reverse(kept.begin(), kept.end());
  return kept;
}

FrameState make_frame_state(const Scene& scene, double scene_time_s) {
  FrameState f;
  f.scene = &scene;
  f.scene_time_s = scene_time_s;
  f.models.reserve(scene.instances.size());
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    f.models.push_back(scene.model_at(i, scene_time_s));
    const Mesh& mesh = scene.meshes.at(scene.instances[i].mesh);
    f.world_bounds.push_back(transform_bounds(mesh_bounds(mesh), f.models.back()));
  }
  return f;
}

ViewState make_view_state(const FrameState& frame, const ViewSetup& setup) {
  ViewState v;
  v.setup = setup;
  v.view_projection = setup.projection * setup.view;
  v.frustum = frustum_from_matrix(v.view_projection);
  for (const Aabb& b : frame.world_bounds) {
    const bool in = intersects(v.frustum, b);
    v.instance_visible.push_back(in ? 1 : 0);
    v.instances_visible += in ? 1 : 0;
  }
  for (const Mirror& m : frame.scene->mirrors) {
    const glm::vec3 right = glm::normalize(glm::cross(m.up, m.normal));
    const glm::vec3 up = glm::cross(m.normal, right);
    const glm::vec3 hx = right * (m.width * 0.5f), hy = up * (m.height * 0.5f);
    Aabb b{m.center, m.center};
    for (const glm::vec3 c : {m.center - hx - hy, m.center + hx - hy, m.center + hx + hy, m.center - hx + hy}) {
      b.min = glm::min(b.min, c);
      b.max = glm::max(b.max, c);
    }
    const bool in = intersects(v.frustum, b);
    // The test MirrorPass::draw_level makes at level 0: the two must agree.
    const bool facing = glm::dot(mirror_plane(m), glm::vec4(setup.eye_m, 1.0f)) > 0.0f;
    v.mirror_visible.push_back(in ? 1 : 0);
    v.mirror_facing.push_back(facing ? 1 : 0);
    v.mirrors_visible += in ? 1 : 0;
    v.mirrors_facing += in && facing ? 1 : 0;
  }
  return v;
}

}  // namespace wallsync::render
