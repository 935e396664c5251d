#include "render/view_setup.h"

namespace wallsync::render {

ViewSetup to_view_setup(const config::TileView& v, config::Eye eye, const std::string& name,
                        glm::ivec4 viewport) {
  ViewSetup out;
  out.name = name;
  out.eye = eye;
  out.view = glm::mat4(v.view);
  out.projection = glm::mat4(v.projection);
  out.projection_infinite = glm::mat4(v.projection_infinite);
  out.eye_m = glm::vec3(v.eye_m);
  out.viewport = viewport;
  return out;
}

ViewSetup tile_view_setup(const config::Config& config, config::TileId tile, config::Eye eye,
                          const glm::dvec3& head_offset_m) {
  const config::TileConfig& t = config.tile(tile);
  // The geometry's own tile_view keeps grid tiles on the canvas pixel lattice.
  const config::TileView v =
      head_offset_m == glm::dvec3(0.0)
          ? config::tile_view(config, tile, eye)
          : config::tile_view(config, tile, config::eye_position(config, eye) + head_offset_m);
  return to_view_setup(v, eye, t.name,
                       {0, 0, static_cast<int>(config.display.width_px),
                        static_cast<int>(config.display.height_px)});
}

ViewSetup full_wall_view_setup(const config::Config& config, config::Eye eye,
                               const glm::dvec3& head_offset_m) {
  const config::TileView v =
      head_offset_m == glm::dvec3(0.0)
          ? config::full_wall_view(config, eye)
          : config::full_wall_view(config, config::eye_position(config, eye) + head_offset_m);
  return to_view_setup(v, eye, "full",
                       {0, 0, static_cast<int>(config.wall.canvas_width_px),
                        static_cast<int>(config.wall.canvas_height_px)});
}

}  // namespace wallsync::render
