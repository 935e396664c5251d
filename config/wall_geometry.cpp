#include "config/wall_geometry.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace wallsync::config {
namespace {

using glm::dvec3;

// Contract violations are bugs (STYLE.md point 5): abort loudly.
void require(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: wall geometry: %s\n", what);
    std::abort();
  }
}

bool finite(const dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// Below this sine of the angle between pb - pa and pc - pa the corners count
// as collinear: the basis would lose about half of the double mantissa.
constexpr double kMinCornerSine = 1e-9;
// The eye must be farther from the screen plane than this fraction of its
// distance to the corners; closer, d loses too many digits to cancellation.
constexpr double kMinEyeDistanceRatio = 1e-9;

// Why a screen/eye pair cannot be projected, or empty when it can.
std::string view_problem(const dvec3& pa, const dvec3& pb, const dvec3& pc, const dvec3& eye,
                         double near_m, double far_m) {
  if (!finite(pa) || !finite(pb) || !finite(pc) || !finite(eye))
    return "corners or eye are not finite";
  if (!(near_m > 0.0 && near_m < far_m && std::isfinite(far_m)))
    return "near/far planes are not 0 < near < far";
  const dvec3 across = pb - pa;
  const dvec3 up = pc - pa;
  const double la = glm::length(across);
  const double lu = glm::length(up);
  if (!(la > 0.0 && lu > 0.0) || glm::length(glm::cross(across, up)) <= kMinCornerSine * la * lu)
    return "corners pa, pb, pc are collinear";
  const dvec3 vn = glm::normalize(glm::cross(across, up));
  const double d = -glm::dot(vn, pa - eye);
  const double reach =
      std::max({glm::length(pa - eye), glm::length(pb - eye), glm::length(pc - eye)});
  if (!(d > kMinEyeDistanceRatio * reach)) return "eye is not in front of the screen";
  return {};
}

// The grid wall's frame and pixel lattice (see the header's top comment).
struct Lattice {
  dvec3 center{0.0};
  dvec3 right{1.0, 0.0, 0.0};
  dvec3 up{0.0, 1.0, 0.0};
  double left_m = 0.0;  // x of the top-left lattice origin in the wall frame
  double top_m = 0.0;   // y of it
  double px_per_m_x = 1.0;
  double px_per_m_y = 1.0;
};

Lattice make_lattice(const WallConfig& wall, const DisplayConfig& display) {
  const double yaw = glm::radians(wall.yaw_deg);
  const double pitch = glm::radians(wall.pitch_deg);
  Lattice g;
  g.center = wall.center_m;
  // Columns of Ry(yaw) * Rx(pitch) applied to the wall frame's x and y axes.
  g.right = dvec3(std::cos(yaw), 0.0, -std::sin(yaw));
  g.up = dvec3(std::sin(pitch) * std::sin(yaw), std::cos(pitch), std::sin(pitch) * std::cos(yaw));
  const double width_m = wall.columns * wall.tile_width_m + (wall.columns - 1) * wall.bezel_x_m;
  const double height_m = wall.rows * wall.tile_height_m + (wall.rows - 1) * wall.bezel_y_m;
  g.left_m = -0.5 * width_m;
  g.top_m = 0.5 * height_m;
  g.px_per_m_x = display.width_px / wall.tile_width_m;
  g.px_per_m_y = display.height_px / wall.tile_height_m;
  return g;
}

dvec3 lattice_point(const Lattice& g, double x_px, double y_px) {
  return g.center + (g.left_m + x_px / g.px_per_m_x) * g.right +
         (g.top_m - y_px / g.px_per_m_y) * g.up;
}

// Screen corners (pa, pb, pc) of a pixel rectangle of the lattice.
struct Corners {
  dvec3 pa, pb, pc;
};
Corners lattice_corners(const Lattice& g, double x_px, double y_px, double w_px, double h_px) {
  return {lattice_point(g, x_px, y_px + h_px), lattice_point(g, x_px + w_px, y_px + h_px),
          lattice_point(g, x_px, y_px)};
}

// Whole-pixel origin of grid cell `index` along one axis.
std::int64_t cell_origin_px(int index, std::uint32_t tile_px, double gap_px) {
  return static_cast<std::int64_t>(index) * tile_px + std::llround(index * gap_px);
}

// snprintf rather than string concatenation: GCC 12 at -O3 reports a false
// -Wrestrict on `"r" + std::to_string(...)`.
std::string grid_tile_name(int row, int col) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "r%dc%d", row, col);
  return buf;
}

std::string format_vec(const dvec3& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%g, %g, %g)", v.x, v.y, v.z);
  return buf;
}

}  // namespace

void layout_grid(WallConfig& wall, const DisplayConfig& display) {
  require(wall.is_grid, "layout_grid on an explicit wall");
  require(wall.rows > 0 && wall.columns > 0 && wall.tile_width_m > 0.0 &&
              wall.tile_height_m > 0.0 && display.width_px > 0 && display.height_px > 0,
          "layout_grid needs positive sizes");
  const Lattice g = make_lattice(wall, display);
  const double gap_x_px = wall.bezel_x_m * g.px_per_m_x;
  const double gap_y_px = wall.bezel_y_m * g.px_per_m_y;
  const double pitch_x_m = wall.tile_width_m + wall.bezel_x_m;
  const double pitch_y_m = wall.tile_height_m + wall.bezel_y_m;

  wall.tiles.clear();
  wall.tiles.reserve(static_cast<std::size_t>(wall.rows) * wall.columns);
  for (int row = 0; row < wall.rows; ++row) {
    for (int col = 0; col < wall.columns; ++col) {
      TileConfig t;
      t.name = grid_tile_name(row, col);
      t.row = row;
      t.column = col;
      const double x0 = g.left_m + col * pitch_x_m;
      const double y1 = g.top_m - row * pitch_y_m;
      const double y0 = y1 - wall.tile_height_m;
      t.pa = g.center + x0 * g.right + y0 * g.up;
      t.pb = g.center + (x0 + wall.tile_width_m) * g.right + y0 * g.up;
      t.pc = g.center + x0 * g.right + y1 * g.up;
      t.canvas_x_px = cell_origin_px(col, display.width_px, gap_x_px);
      t.canvas_y_px = cell_origin_px(row, display.height_px, gap_y_px);
      wall.tiles.push_back(std::move(t));
    }
  }
  wall.canvas_width_px =
      cell_origin_px(wall.columns - 1, display.width_px, gap_x_px) + display.width_px;
  wall.canvas_height_px =
      cell_origin_px(wall.rows - 1, display.height_px, gap_y_px) + display.height_px;
}

std::pair<double, double> grid_canvas_size_px(const WallConfig& wall, const DisplayConfig& display) {
  const Lattice g = make_lattice(wall, display);
  return {wall.columns * static_cast<double>(display.width_px) + (wall.columns - 1) * wall.bezel_x_m * g.px_per_m_x,
          wall.rows * static_cast<double>(display.height_px) + (wall.rows - 1) * wall.bezel_y_m * g.px_per_m_y};
}

void layout_canvas(WallConfig& wall, const DisplayConfig& display) {
  std::int64_t width = 0;
  std::int64_t height = 0;
  for (const TileConfig& t : wall.tiles) {
    require(t.canvas_x_px >= 0 && t.canvas_y_px >= 0, "negative canvas position");
    width = std::max<std::int64_t>(width, t.canvas_x_px + display.width_px);
    height = std::max<std::int64_t>(height, t.canvas_y_px + display.height_px);
  }
  wall.canvas_width_px = width;
  wall.canvas_height_px = height;
}

glm::dvec3 eye_position(const Config& config, Eye eye) {
  const dvec3& center = config.viewer.eye_m;
  if (eye == Eye::kCenter) return center;
  const dvec3 half = (0.5 * config.display.eye_separation_m) * glm::normalize(config.viewer.right);
  return eye == Eye::kLeft ? center - half : center + half;
}

TileView kooima_view(const glm::dvec3& pa, const glm::dvec3& pb, const glm::dvec3& pc,
                     const glm::dvec3& eye, double near_m, double far_m) {
  const std::string problem = view_problem(pa, pb, pc, eye, near_m, far_m);
  require(problem.empty(), problem.c_str());

  const dvec3 across = pb - pa;
  const dvec3 up = pc - pa;
  const dvec3 vr = glm::normalize(across);
  const dvec3 vn = glm::normalize(glm::cross(across, up));
  const dvec3 vu = glm::cross(vn, vr);  // orthonormal even for a parallelogram
  const dvec3 va = pa - eye;
  const dvec3 vb = pb - eye;
  const dvec3 vc = pc - eye;
  const double d = -glm::dot(vn, va);
  const double n = near_m;
  const double f = far_m;
  const double scale = n / d;

  TileView out;
  out.eye_m = eye;
  FrustumExtents& e = out.extents;
  e.left = glm::dot(vr, va) * scale;
  e.right = glm::dot(vr, vb) * scale;
  e.bottom = glm::dot(vu, va) * scale;
  e.top = glm::dot(vu, vc) * scale;
  e.near = n;
  e.far = f;
  e.shear = glm::dot(vr, up) / glm::dot(vu, up);

  // view = M^T * T(-eye); glm is column-major: m[column][row].
  glm::dmat4 view(1.0);
  for (int c = 0; c < 3; ++c) {
    view[c][0] = vr[c];
    view[c][1] = vu[c];
    view[c][2] = vn[c];
  }
  view[3][0] = -glm::dot(vr, eye);
  view[3][1] = -glm::dot(vu, eye);
  view[3][2] = -glm::dot(vn, eye);
  out.view = view;

  // Eye-space shear x' = x - s * (y + (ay / d) * z): on the screen plane
  // (z = -d) it is x - s * (y - ay), which moves the slanted left edge onto
  // x = ax. z and w are untouched, so depth is as for the plain frustum.
  glm::dmat4 shear(1.0);
  const double ay = glm::dot(vu, va);
  shear[1][0] = -e.shear;
  shear[2][0] = -e.shear * ay / d;

  const double rl = e.right - e.left;
  const double tb = e.top - e.bottom;
  glm::dmat4 frustum(0.0);
  frustum[0][0] = 2.0 * n / rl;
  frustum[1][1] = 2.0 * n / tb;
  frustum[2][0] = (e.right + e.left) / rl;
  frustum[2][1] = (e.top + e.bottom) / tb;
  frustum[2][3] = -1.0;
  glm::dmat4 infinite = frustum;
  frustum[2][2] = -(f + n) / (f - n);
  frustum[3][2] = -2.0 * f * n / (f - n);
  infinite[2][2] = kInfiniteEpsilon - 1.0;
  infinite[3][2] = (kInfiniteEpsilon - 2.0) * n;
  out.projection = frustum * shear;
  out.projection_infinite = infinite * shear;
  return out;
}

PixelRect tile_pixel_rect(const Config& config, TileId tile) {
  const TileConfig& t = config.tile(tile);
  return {t.canvas_x_px, t.canvas_y_px, config.display.width_px, config.display.height_px};
}

TileView tile_view(const Config& config, TileId tile, Eye eye) {
  return tile_view(config, tile, eye_position(config, eye));
}

TileView tile_view(const Config& config, TileId tile, const glm::dvec3& eye_m) {
  const TileConfig& t = config.tile(tile);
  if (!config.wall.is_grid)
    return kooima_view(t.pa, t.pb, t.pc, eye_m, config.viewer.near_m, config.viewer.far_m);
  const Lattice g = make_lattice(config.wall, config.display);
  const PixelRect r = tile_pixel_rect(config, tile);
  const Corners c = lattice_corners(g, static_cast<double>(r.x), static_cast<double>(r.y),
                                    static_cast<double>(r.width), static_cast<double>(r.height));
  return kooima_view(c.pa, c.pb, c.pc, eye_m, config.viewer.near_m, config.viewer.far_m);
}

TileView full_wall_view(const Config& config, Eye eye) {
  return full_wall_view(config, eye_position(config, eye));
}

TileView full_wall_view(const Config& config, const glm::dvec3& eye_m) {
  require(config.wall.is_grid, "full_wall_view on an explicit-corner wall");
  const Lattice g = make_lattice(config.wall, config.display);
  const Corners c = lattice_corners(g, 0.0, 0.0, static_cast<double>(config.wall.canvas_width_px),
                                    static_cast<double>(config.wall.canvas_height_px));
  return kooima_view(c.pa, c.pb, c.pc, eye_m, config.viewer.near_m, config.viewer.far_m);
}

Status validate_views(const Config& config) { return validate_views(config, dvec3(0.0)); }

Status validate_views(const Config& config, const glm::dvec3& head_offset_m) {
  const bool stereo = config.display.stereo == StereoMode::kQuad;
  const Eye eyes[] = {Eye::kCenter, Eye::kLeft, Eye::kRight};
  const char* eye_names[] = {"the eye", "the left eye", "the right eye"};
  const Lattice g = config.wall.is_grid ? make_lattice(config.wall, config.display) : Lattice{};
  for (const TileConfig& t : config.wall.tiles) {
    Corners c{t.pa, t.pb, t.pc};
    if (config.wall.is_grid)
      c = lattice_corners(g, static_cast<double>(t.canvas_x_px), static_cast<double>(t.canvas_y_px),
                          config.display.width_px, config.display.height_px);
    for (int i = 0; i < (stereo ? 3 : 1); ++i) {
      const dvec3 eye = eye_position(config, eyes[i]) + head_offset_m;
      const std::string problem =
          view_problem(c.pa, c.pb, c.pc, eye, config.viewer.near_m, config.viewer.far_m);
      if (problem.empty()) continue;
      return make_error(ErrorCode::kInvalidInput,
                        "tile '" + t.name + "' cannot be projected for " + eye_names[i] + " at " +
                            format_vec(eye) + ": " + problem +
                            ", expected finite non-collinear corners, the eye on the side the "
                            "screen faces, and 0 < near < far",
                        t.where);
    }
  }
  return {};
}

}  // namespace wallsync::config
