// Wavefront OBJ models (through tinyobjloader) as meshes and scenes.
//
// Before tinyobjloader parses the file, every face line is checked: each
// vertex, texture and normal index must be a non-zero integer that refers to
// an element defined above it (negative = relative). A violation is an Error
// at FILE:LINE; a missing or unreadable file is an Error naming the file.
// Normals missing from the file are computed (area-weighted, smooth).
// Thread safety: reentrant.
#pragma once

#include <string>
#include <vector>

#include "config/result.h"
#include "render/mesh.h"
#include "render/scene.h"

namespace wallsync::render {

// One Mesh per OBJ object/group that has faces.
Result<std::vector<Mesh>> load_obj_meshes(const std::string& path);
// The model at the origin (one instance per mesh) under one default point light.
Result<Scene> load_obj_scene(const std::string& path);

}  // namespace wallsync::render
