// The checks load_obj_meshes runs on an OBJ file's text before tinyobjloader
// parses it (tinyobjloader accepts, and then mis-reads, what these refuse).
//
// v, vt and vn coordinates must be numbers, finite and within the limits
// below (three of v and vn, at least one of vt); face references must be non-zero integers that refer to an element
// defined above them (negative = relative), at least three per face. A
// violation is an Error at FILE:LINE. Thread safety: pure functions.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "config/result.h"

namespace wallsync::render {

// Vertex positions: the renderer computes in float, and cross products (face
// normals, shadow volumes) multiply two coordinates, so 1e18 squared must
// still fit a float (3.4e38); 1e20 would overflow into unlit or lost faces.
inline constexpr double kMaxObjPositionMagnitude = 1e18;
// Normals are normalized in double on load, so only storing them as floats
// limits them; texture coordinates are not kept, so the same float limit.
inline constexpr double kMaxObjNormalMagnitude = std::numeric_limits<float>::max();
inline constexpr double kMaxObjTextureMagnitude = std::numeric_limits<float>::max();

// Faces with more than 255 corners, as (face ordinal in file order, corner
// count): tinyobjloader keeps a face's corner count in one byte.
using LargeObjFaces = std::vector<std::pair<std::size_t, std::size_t>>;

// Checks `text` (the contents of `path`); fills `large` on success. A trailing
// '#' comment on a v, vt, vn or f line is blanked (tinyobjloader would read
// it as a number).
Status check_obj_text(std::string& text, const std::string& path, LargeObjFaces& large);

}  // namespace wallsync::render
