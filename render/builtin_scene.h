// Built-in scenes, chosen by name from the config (scene.builtin).
//
// "courtyard": a ground plane, closed occluders (two boxes, a torus, two
// spheres, two pillars for side walls of a CAVE), one point light and a
// planar mirror, animated deterministically by scene_time (a torus spinning,
// a sphere bobbing, a box orbiting). One sphere floats in front of a wall at
// z = 0 so that stereo shows negative parallax.
// "empty": no geometry, one light (for tests and sync-only timing).
// Thread safety: pure functions.
#pragma once

#include <string>

#include "config/config.h"
#include "config/result.h"
#include "render/scene.h"

namespace wallsync::render {

// Builds each of config::builtin_scene_names() (the names config validation
// accepts; a test holds the two together). An unknown name is an error
// listing the known ones.
Result<Scene> make_builtin_scene(const std::string& name);

}  // namespace wallsync::render
