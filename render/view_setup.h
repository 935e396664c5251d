// What one draw of the scene needs to know about its view: matrices from the
// wall geometry (Kooima off-axis frusta, config/wall_geometry.h) converted to
// float, the eye, and the pixel rectangle of the target it covers.
//
// Viewports are in GL convention (origin bottom-left of the target). A tile
// render covers its whole framebuffer; the CAVE reference canvas draws each
// tile into its own sub-rectangle of one framebuffer.
// Thread safety: pure functions and values.
#pragma once

#include <string>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "config/config.h"
#include "config/wall_geometry.h"

namespace wallsync::render {

struct ViewSetup {
  std::string name;  // tile name, or "full"
  config::Eye eye = config::Eye::kCenter;
  glm::mat4 view{1.0f};
  glm::mat4 projection{1.0f};
  glm::mat4 projection_infinite{1.0f};  // for shadow volumes (issue 6)
  glm::vec3 eye_m{0.0f};
  glm::ivec4 viewport{0, 0, 0, 0};  // x, y (bottom-left), width, height in the target
};

// The view of `tile` for `eye`, the viewer's eye moved by `head_offset_m`.
ViewSetup tile_view_setup(const config::Config& config, config::TileId tile, config::Eye eye,
                          const glm::dvec3& head_offset_m = glm::dvec3(0.0));
// Planar grid walls: the whole canvas (bezels included) from one frustum.
ViewSetup full_wall_view_setup(const config::Config& config, config::Eye eye,
                               const glm::dvec3& head_offset_m = glm::dvec3(0.0));
ViewSetup to_view_setup(const config::TileView& v, config::Eye eye, const std::string& name,
                        glm::ivec4 viewport);

}  // namespace wallsync::render
