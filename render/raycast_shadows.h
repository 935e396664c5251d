// Ray-cast shadow oracle: for each pixel of a depth image, is the surface point
// it shows lit by each light? An independent check of the stencil passes.
//
// Each pixel centre is un-projected with inverse(projection * view) from its
// window depth (float in [0, 1] as GL writes it; a finite or an infinite-far
// projection both work; depth >= 1 is background and never in shadow). A ray
// goes from that world point to the light (a point light's position; for a
// directional light, against its direction to infinity) and is tested against
// every caster triangle (Moller-Trumbore in double, any hit, through a BVH).
//
// Self-shadowing: the depth image only locates the surface to within its
// precision, so hits closer than t_min are ignored, where
//   t_min = depth_slack_ulps x (world distance of one depth step of 2^-24 at
//           that pixel) + relative_offset x (eye-to-point distance);
// and, if a primitive-ID image of the same view is given, the pixel's own
// triangle is never an occluder (the robust remedy at grazing light).
// Alpha-tested (fence) meshes: a ray that meets one of their triangles inside a
// hole of the cut-out (fence.h, evaluated at the hit point's model-space
// position, interpolated by barycentrics) passes through.
// A pixel is on a shadow edge when its state differs from one of its 8
// neighbours that also shows a surface: comparisons should leave those out.
// Images are row-major, top row first (cpu_raster.h); flip GL read-backs with
// flip_rows first.
// Thread safety: ShadowCasters is immutable after construction; const methods
// may run concurrently.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "render/mesh.h"
#include "render/shadow_volume_geometry.h"

namespace wallsync::render {

class ShadowCasters {
 public:
  // Every instance with casts_shadows.
  ShadowCasters(const std::vector<Mesh>& meshes, const std::vector<MeshInstance>& instances);
  // The instances i with include[i] != 0 (e.g. only those that get volumes).
  // Requires: include.size() == instances.size().
  ShadowCasters(const std::vector<Mesh>& meshes, const std::vector<MeshInstance>& instances,
                const std::vector<std::uint8_t>& include);

  // Whether a caster triangle other than `skip_id` (0: none skipped) meets the
  // ray from `from` towards the light at a distance in (t_min, distance to the light).
  bool occluded(const glm::dvec3& from, const ShadowLight& light, double t_min,
                std::uint32_t skip_id = 0) const;

  std::size_t triangle_count() const { return tris_.size(); }

 private:
  struct Triangle {
    glm::dvec3 a, e1, e2;  // a, b - a, c - a
    std::uint32_t id;
    bool fence;                  // alpha-tested: holes let rays through
    glm::dvec3 ma, me1, me2;  // the same corners in model space (fences only)
  };
  struct Node {
    glm::dvec3 lo, hi;
    std::uint32_t first;  // leaf: first triangle; inner: right child (left is next node)
    std::uint32_t count;  // triangles in a leaf, 0 for an inner node
  };
  void build(std::uint32_t first, std::uint32_t count);
  bool hits(const Triangle& t, const glm::dvec3& o, const glm::dvec3& d, double t_min, double t_max) const;

  std::vector<Triangle> tris_;
  std::vector<Node> nodes_;
};

struct RayCastOptions {
  double depth_slack_ulps = 8.0;
  double relative_offset = 1e-6;
};

struct LightShadowMask {
  std::vector<std::uint8_t> in_shadow;  // per pixel
  std::vector<std::uint8_t> edge;       // per pixel: shadow state changes within 1 px
  std::size_t shadowed = 0;
  std::size_t edges = 0;
};

struct ShadowOracleImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> surface;   // 1 where the depth image shows a surface
  std::vector<LightShadowMask> lights;  // in the order of the lights given
};

// Requires: depth.size() == width * height (and ids, when given, the same).
ShadowOracleImage raycast_shadows(const std::vector<float>& depth, int width, int height,
                                  const glm::dmat4& view, const glm::dmat4& projection,
                                  const std::vector<ShadowLight>& lights, const ShadowCasters& casters,
                                  const RayCastOptions& options = {},
                                  const std::vector<std::uint32_t>* ids = nullptr);

struct MaskComparison {
  std::size_t compared = 0;  // surface pixels off shadow edges (and not excluded)
  std::size_t agree = 0;
  std::size_t excluded = 0;  // surface pixels left out
  double agreement() const { return compared ? static_cast<double>(agree) / static_cast<double>(compared) : 1.0; }
};

// Compares light `light`'s oracle mask with another mask (1 = in shadow, top
// row first: flip GL read-backs first) on surface pixels away from the oracle's
// shadow edges and, when given, where `also_exclude` is 0 (e.g. Warnock's
// ambiguous flags). Requires: sizes match, light < oracle.lights.size().
MaskComparison compare_shadow_mask(const ShadowOracleImage& oracle, std::size_t light,
                                   const std::vector<std::uint8_t>& in_shadow_top_first,
                                   const std::vector<std::uint8_t>* also_exclude = nullptr);

}  // namespace wallsync::render
