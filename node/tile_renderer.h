// The narrow boundary between the node's frame loop and rendering (STYLE.md point 8).
//
// A TileRenderer draws one frame into the back buffer(s) of every tile (and
// eye) its node drives, and on swap() makes those the front buffers that the
// simulated display scans out at the next retrace. Implementations: the null
// renderer (simulated render cost only, for sync-only runs) and the GL
// renderer (render/ behind an adapter in node/). The frame loop owns timing;
// a renderer reports what it measured.
// Thread safety: one thread (the node's frame loop) calls all methods.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "config/result.h"

namespace wallsync::node {

struct FrameInput {
  std::int64_t frame = 0;
  double scene_time_s = 0.0;       // drives animation; identical on every node for a frame
  glm::dvec3 head_offset_m{0.0};   // tracked head, added to the config's viewer eye
};

struct PassTiming {
  std::string name;   // e.g. "ambient", "volume.light0", "mirror.level1"
  std::string tile;   // tile name
  double ms_gpu = 0.0;
};

struct RenderTiming {
  double ms_render = 0.0;  // CPU time spent in render()
  double ms_gpu = 0.0;     // sum of GPU timer queries (0 for the null renderer)
  std::vector<PassTiming> passes;  // the passes that ran, in order
};

class TileRenderer {
 public:
  virtual ~TileRenderer() = default;
  // Draws `in` into the back buffers. Errors are runtime failures (e.g. lost context).
  virtual Result<RenderTiming> render(const FrameInput& in) = 0;
  // Hands the frame over: back buffers become front buffers. Called ahead of
  // the retrace the display flips on.
  virtual void swap() = 0;
  // The flip has happened: show the front buffers where something shows them
  // (windows) and save them. Called once per swap(), at the flip.
  virtual void display() {}
};

}  // namespace wallsync::node
