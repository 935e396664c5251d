// CPU oracle benchmarks: Warnock run time and mismatch per subdivision-depth
// limit, the brute-force reference, shadow-volume construction and the
// ray-cast shadow oracle, on a static copy of the built-in courtyard layout
// (ground, boxes, towers, torus, spheres: 6 instances, ~4.5k triangles) seen
// through one 200 x 120 tile.
#include <benchmark/benchmark.h>

#include <glm/ext/matrix_clip_space.hpp>
#include <glm/ext/matrix_transform.hpp>

#include "render/mesh_topology.h"
#include "render/primitives.h"
#include "render/raycast_shadows.h"
#include "render/shadow_volume_geometry.h"
#include "render/warnock.h"

namespace {

using namespace wallsync::render;

constexpr int kW = 200;
constexpr int kH = 120;

struct BenchScene {
  std::vector<Mesh> meshes;
  std::vector<MeshInstance> instances;
  glm::dmat4 view = glm::lookAt(glm::dvec3(0.5, 2.0, 5.0), glm::dvec3(0.0, 0.8, -1.5), glm::dvec3(0, 1, 0));
  glm::dmat4 projection = glm::perspective(0.9, double(kW) / kH, 0.1, 100.0);
  ShadowLight light = ShadowLight::point({2.5, 5.0, 2.0});

  BenchScene() {
    meshes = {make_plane("ground", 30.0f), make_box("cube", glm::vec3(1.0f)),
              make_box("tower", glm::vec3(0.6f, 1.8f, 0.6f)), make_torus("torus", 0.5f, 0.15f, 48, 24),
              make_sphere("sphere", 1.0f, 40, 20), make_box("pillar", glm::vec3(0.5f, 2.5f, 0.5f))};
    auto at = [](glm::vec3 p, float s = 1.0f) {
      return glm::scale(glm::translate(glm::mat4(1.0f), p), glm::vec3(s));
    };
    add(0, glm::mat4(1.0f));
    add(1, at({-1.2f, 0.5f, -1.5f}) * glm::rotate(glm::mat4(1.0f), 0.4f, glm::vec3(0, 1, 0)));
    add(2, at({1.8f, 0.9f, -3.0f}));
    add(3, at({0.3f, 1.3f, -1.0f}));
    add(4, at({1.0f, 0.7f, -0.8f}, 0.4f));
    add(4, at({-0.4f, 1.6f, 0.6f}, 0.2f));
    add(5, at({-3.0f, 1.25f, 0.5f}));
    add(5, at({3.0f, 1.25f, -0.5f}));
  }
  void add(std::uint32_t mesh, const glm::mat4& model) {
    MeshInstance inst;
    inst.mesh = mesh;
    inst.model = model;
    inst.first_primitive_id = next_id_;
    next_id_ += static_cast<std::uint32_t>(meshes[mesh].indices.size() / 3);
    instances.push_back(inst);
  }
  std::vector<ScreenPolygon> project() const {
    return project_scene(meshes, instances, projection * view, kW, kH);
  }

 private:
  std::uint32_t next_id_ = 1;
};

const BenchScene& scene() {
  static const BenchScene s;
  return s;
}

// Arg: depth limit (-1: exact, down to single pixels).
void BM_WarnockDepthLimit(benchmark::State& state) {
  const auto polys = scene().project();
  static const IdImage exact = warnock_id_image(scene().project(), kW, kH).image;
  WarnockOptions opt;
  opt.max_depth = static_cast<int>(state.range(0));
  WarnockResult r;
  for (auto _ : state) {
    r = warnock_id_image(polys, kW, kH, opt);
    benchmark::DoNotOptimize(r.image.ids.data());
  }
  const std::size_t mismatch = count_mismatches(exact, r.image);
  state.counters["mismatch_px"] = static_cast<double>(mismatch);
  state.counters["mismatch_pct"] = 100.0 * static_cast<double>(mismatch) / (kW * kH);
  state.counters["ambiguous_px"] = static_cast<double>(exact.ambiguous_count);
  state.counters["leaf_px"] = static_cast<double>(r.stats.leaf_pixels);
  state.counters["regions"] = static_cast<double>(r.stats.regions);
}
BENCHMARK(BM_WarnockDepthLimit)->DenseRange(0, 8)->Arg(-1)->Unit(benchmark::kMillisecond);

void BM_ProjectScene(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(scene().project().data());
  state.counters["polygons"] = static_cast<double>(scene().project().size());
}
BENCHMARK(BM_ProjectScene)->Unit(benchmark::kMillisecond);

void BM_ReferencePointSampling(benchmark::State& state) {
  const auto polys = scene().project();
  for (auto _ : state) benchmark::DoNotOptimize(reference_id_image(polys, kW, kH).ids.data());
}
BENCHMARK(BM_ReferencePointSampling)->Unit(benchmark::kMillisecond);

void BM_ShadowVolumesAllCasters(benchmark::State& state) {
  std::vector<MeshTopology> topo;
  for (const Mesh& m : scene().meshes) topo.push_back(build_topology(m).value());
  std::size_t triangles = 0;
  for (auto _ : state) {
    triangles = 0;
    for (const MeshInstance& inst : scene().instances) {
      if (!check_closed_manifold(topo[inst.mesh]).closed) continue;
      const ShadowVolume v = build_shadow_volume(topo[inst.mesh], glm::dmat4(inst.model), scene().light);
      triangles += v.indices.size() / 3;
    }
    benchmark::DoNotOptimize(triangles);
  }
  state.counters["volume_triangles"] = static_cast<double>(triangles);
}
BENCHMARK(BM_ShadowVolumesAllCasters)->Unit(benchmark::kMillisecond);

void BM_RaycastShadows(benchmark::State& state) {
  const IdImage img = warnock_id_image(scene().project(), kW, kH).image;
  const ShadowCasters casters(scene().meshes, scene().instances);
  std::size_t shadowed = 0;
  for (auto _ : state) {
    const ShadowOracleImage out = raycast_shadows(img.depth, kW, kH, scene().view, scene().projection,
                                                  {scene().light}, casters, {}, &img.ids);
    shadowed = out.lights[0].shadowed;
    benchmark::DoNotOptimize(shadowed);
  }
  state.counters["shadowed_px"] = static_cast<double>(shadowed);
  state.counters["caster_triangles"] = static_cast<double>(casters.triangle_count());
}
BENCHMARK(BM_RaycastShadows)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
