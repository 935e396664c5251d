#include "render/warnock.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace wallsync::render {
namespace {

struct Region {
  int x0, y0, x1, y1;  // pixels [x0, x1) x [y0, y1)
};

class Subdivider {
 public:
  Subdivider(const std::vector<ScreenPolygon>& polygons, const WarnockOptions& options, IdImage& image,
             WarnockStats& stats)
      : polys_(polygons), opt_(options), eps_(options.raster.edge_epsilon_px), img_(image), stats_(stats) {}

  void run(const Region& r, const std::vector<std::uint32_t>& parent, int depth) {
    ++stats_.regions;
    if (depth > stats_.deepest) stats_.deepest = depth;
    // Corner sample points of the region: the outermost pixel centres.
    const double cx[2] = {r.x0 + 0.5, r.x1 - 0.5}, cy[2] = {r.y0 + 0.5, r.y1 - 0.5};
    std::vector<std::uint32_t> cand;
    cand.reserve(parent.size());
    for (std::uint32_t c : parent)
      if (may_touch(polys_[c], cx, cy)) cand.push_back(c);

    if (cand.empty()) return;  // the image starts as background, not ambiguous
    if (cand.size() == 1) {
      if (surrounds(polys_[cand[0]], cx, cy)) fill(r, polys_[cand[0]]);
      else sample(r, cand);  // one polygon: point-sample just it
      return;
    }
    for (std::uint32_t s : cand)
      if (surrounds(polys_[s], cx, cy) && in_front_of_all(s, cand, cx, cy)) {
        fill(r, polys_[s]);
        return;
      }
    const int w = r.x1 - r.x0, h = r.y1 - r.y0;
    if (w == 1 && h == 1) {
      sample(r, cand);
      return;
    }
    if (opt_.max_depth >= 0 && depth >= opt_.max_depth) {
      approximate(r, cand);
      return;
    }
    const int mx = w > 1 ? r.x0 + w / 2 : r.x1, my = h > 1 ? r.y0 + h / 2 : r.y1;
    for (const Region& child : {Region{r.x0, r.y0, mx, my}, Region{mx, r.y0, r.x1, my},
                                Region{r.x0, my, mx, r.y1}, Region{mx, my, r.x1, r.y1}})
      if (child.x0 < child.x1 && child.y0 < child.y1) run(child, cand, depth + 1);
  }

 private:
  // False only when no centre of the region is within eps of the polygon.
  bool may_touch(const ScreenPolygon& p, const double cx[2], const double cy[2]) const {
    if (p.x_max < cx[0] - eps_ || p.x_min > cx[1] + eps_ || p.y_max < cy[0] - eps_ || p.y_min > cy[1] + eps_)
      return false;
    for (int i = 0; i < p.count; ++i) {
      bool all_out = true;
      for (int a = 0; a < 2 && all_out; ++a)
        for (int b = 0; b < 2 && all_out; ++b) all_out = p.edge_distance(i, cx[a], cy[b]) <= -eps_;
      if (all_out) return false;
    }
    return true;
  }

  // Every centre inside by more than eps (the polygon is convex).
  bool surrounds(const ScreenPolygon& p, const double cx[2], const double cy[2]) const {
    for (int i = 0; i < p.count; ++i)
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
          if (!(p.edge_distance(i, cx[a], cy[b]) > eps_)) return false;
    return true;
  }

  bool in_front_of_all(std::uint32_t s, const std::vector<std::uint32_t>& cand, const double cx[2],
                       const double cy[2]) const {
    const ScreenPolygon& front = polys_[s];
    for (std::uint32_t c : cand) {
      if (c == s) continue;
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
          if (!(front.depth_at(cx[a], cy[b]) + opt_.raster.depth_epsilon <
                polys_[c].depth_at(cx[a], cy[b])))
            return false;
    }
    return true;
  }

  std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(img_.width) + static_cast<std::size_t>(x);
  }

  void fill(const Region& r, const ScreenPolygon& p) {
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        img_.ids[index(x, y)] = p.id;
        img_.depth[index(x, y)] = static_cast<float>(p.depth_at(x + 0.5, y + 0.5));
      }
  }

  void sample(const Region& r, const std::vector<std::uint32_t>& cand) {
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        const PixelSample s = sample_pixel(polys_, cand, x + 0.5, y + 0.5, opt_.raster);
        img_.ids[index(x, y)] = s.id;
        img_.ambiguous[index(x, y)] = s.ambiguous;
        img_.depth[index(x, y)] = static_cast<float>(s.depth);
        ++stats_.leaf_pixels;
      }
  }

  void approximate(const Region& r, const std::vector<std::uint32_t>& cand) {
    const double x = 0.5 * (r.x0 + r.x1), y = 0.5 * (r.y0 + r.y1);
    const ScreenPolygon* nearest = nullptr;
    for (std::uint32_t c : cand) {
      const ScreenPolygon& p = polys_[c];
      if (p.covers(x, y) && (!nearest || p.depth_at(x, y) < nearest->depth_at(x, y))) nearest = &p;
    }
    if (nearest) fill(r, *nearest);
    stats_.approximate_pixels += static_cast<std::size_t>(r.x1 - r.x0) * static_cast<std::size_t>(r.y1 - r.y0);
  }

  const std::vector<ScreenPolygon>& polys_;
  const WarnockOptions& opt_;
  const double eps_;
  IdImage& img_;
  WarnockStats& stats_;
};

}  // namespace

WarnockResult warnock_id_image(const std::vector<ScreenPolygon>& polygons, int width, int height,
                               const WarnockOptions& options) {
  WarnockResult result;
  IdImage& img = result.image;
  img.width = width;
  img.height = height;
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  img.ids.assign(n, 0);
  img.ambiguous.assign(n, 0);
  img.depth.assign(n, 1.0f);
  if (n == 0) return result;
  std::vector<std::uint32_t> all(polygons.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint32_t>(i);
  Subdivider(polygons, options, img, result.stats).run(Region{0, 0, width, height}, all, 0);
  for (std::uint8_t a : img.ambiguous) img.ambiguous_count += a != 0 ? 1 : 0;
  return result;
}

WarnockResult warnock_id_image(const std::vector<Mesh>& meshes, const std::vector<MeshInstance>& instances,
                               const glm::dmat4& view_projection, int width, int height,
                               const WarnockOptions& options) {
  return warnock_id_image(project_scene(meshes, instances, view_projection, width, height, options.raster),
                          width, height, options);
}

int full_depth(int width, int height) {
  int depth = 0;
  for (int size = 1; size < std::max(width, height); size *= 2) ++depth;
  return depth;
}

std::size_t count_mismatches(const IdImage& exact, const std::vector<std::uint32_t>& ids_top_first) {
  if (exact.ids.size() != ids_top_first.size()) {
    std::fprintf(stderr, "wallsync: bug: count_mismatches on images of different sizes\n");
    std::abort();
  }
  std::size_t n = 0;
  for (std::size_t i = 0; i < exact.ids.size(); ++i)
    if (!exact.ambiguous[i] && exact.ids[i] != ids_top_first[i]) ++n;
  return n;
}

std::size_t count_mismatches(const IdImage& exact, const IdImage& other) {
  return count_mismatches(exact, other.ids);
}

}  // namespace wallsync::render
