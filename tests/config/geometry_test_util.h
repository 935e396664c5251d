// Helpers shared by the wall geometry tests: building configs by hand and
// projecting points the way a GL pipeline would (clip = P * V * p, NDC = clip / w,
// NDC -> pixels with y down).
// Thread safety: pure functions.
#pragma once

#include <cstdint>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_inverse.hpp>

#include "config/config.h"
#include "config/wall_geometry.h"

namespace wallsync::config::testing {

struct GridSpec {
  int rows = 1;
  int columns = 1;
  std::uint32_t width_px = 1920;
  std::uint32_t height_px = 1080;
  double tile_width_m = 1.0;
  double tile_height_m = 0.5625;
  double bezel_x_m = 0.0;
  double bezel_y_m = 0.0;
  glm::dvec3 center_m{0.0, 1.5, 0.0};
  double yaw_deg = 0.0;
  double pitch_deg = 0.0;
  glm::dvec3 eye_m{0.0, 1.5, 2.0};
};

inline Config make_grid_config(const GridSpec& s) {
  Config c;
  c.display.width_px = s.width_px;
  c.display.height_px = s.height_px;
  c.wall.is_grid = true;
  c.wall.rows = s.rows;
  c.wall.columns = s.columns;
  c.wall.tile_width_m = s.tile_width_m;
  c.wall.tile_height_m = s.tile_height_m;
  c.wall.bezel_x_m = s.bezel_x_m;
  c.wall.bezel_y_m = s.bezel_y_m;
  c.wall.center_m = s.center_m;
  c.wall.yaw_deg = s.yaw_deg;
  c.wall.pitch_deg = s.pitch_deg;
  c.viewer.eye_m = s.eye_m;
  layout_grid(c.wall, c.display);
  return c;
}

// Normalized device coordinates of room point p (w > 0 assumed).
inline glm::dvec3 project(const TileView& v, const glm::dvec3& p, bool infinite = false) {
  const glm::dvec4 clip =
      (infinite ? v.projection_infinite : v.projection) * v.view * glm::dvec4(p, 1.0);
  return glm::dvec3(clip) / clip.w;
}

// Continuous pixel position (x right, y down) of NDC (x, y) inside `rect`.
inline glm::dvec2 ndc_to_pixel(const glm::dvec3& ndc, double x0, double y0, double width,
                               double height) {
  return {x0 + 0.5 * (ndc.x + 1.0) * width, y0 + 0.5 * (1.0 - ndc.y) * height};
}

inline glm::dvec2 tile_pixel(const Config& c, TileId id, const glm::dvec3& p) {
  const PixelRect r = tile_pixel_rect(c, id);
  return ndc_to_pixel(project(tile_view(c, id), p), static_cast<double>(r.x),
                      static_cast<double>(r.y), static_cast<double>(r.width),
                      static_cast<double>(r.height));
}

inline glm::dvec2 canvas_pixel(const Config& c, const glm::dvec3& p) {
  return ndc_to_pixel(project(full_wall_view(c), p), 0.0, 0.0,
                      static_cast<double>(c.wall.canvas_width_px),
                      static_cast<double>(c.wall.canvas_height_px));
}

// Where the frustum ray through NDC (x, y) meets the plane (point, normal).
inline glm::dvec3 ray_hit(const TileView& v, double ndc_x, double ndc_y, const glm::dvec3& point,
                          const glm::dvec3& normal) {
  const glm::dmat4 inv = glm::inverse(v.projection * v.view);
  const glm::dvec4 h = inv * glm::dvec4(ndc_x, ndc_y, -1.0, 1.0);
  const glm::dvec3 on_near = glm::dvec3(h) / h.w;
  const glm::dvec3 dir = on_near - v.eye_m;
  const double t = glm::dot(point - v.eye_m, normal) / glm::dot(dir, normal);
  return v.eye_m + t * dir;
}

// The grid wall's axes as the header defines them: Ry(yaw) * Rx(pitch).
struct WallAxes {
  glm::dvec3 right, up, normal;
};
inline WallAxes wall_axes(double yaw_deg, double pitch_deg) {
  const double y = glm::radians(yaw_deg);
  const double p = glm::radians(pitch_deg);
  const glm::dmat3 ry(glm::dvec3(std::cos(y), 0, -std::sin(y)), glm::dvec3(0, 1, 0),
                      glm::dvec3(std::sin(y), 0, std::cos(y)));
  const glm::dmat3 rx(glm::dvec3(1, 0, 0), glm::dvec3(0, std::cos(p), std::sin(p)),
                      glm::dvec3(0, -std::sin(p), std::cos(p)));
  const glm::dmat3 m = ry * rx;
  return {m[0], m[1], m[2]};
}

}  // namespace wallsync::config::testing
