// Wavefront OBJ models (through tinyobjloader) as meshes and scenes, with
// the Kd/Ks/Ns of their `mtllib` materials (render/obj_materials.h).
//
// The path must name a regular file of at most kMaxObjFileBytes (a directory,
// FIFO or /dev/zero is refused before it is read). Before tinyobjloader parses
// the text, render/obj_text_check.h checks it: coordinates finite and within
// range, face indices defined above their use. A violation is an Error at
// FILE:LINE; a missing or unreadable file is an Error naming the file.
// Polygon faces, concave ones too, are split by render/polygon_triangulation.h
// with the face's winding. File normals are normalized. A corner without one
// gets a computed normal (area-weighted over the faces that share its vertex
// and also lack one: the face's own normal for a lone corner); the other
// corners keep the file's. A zero-length file normal (`vn 0 0 0`, an
// exporter's glitch the shader would turn into NaN) counts as none and is
// computed the same way rather than refused: the model still loads and shades.
// Thread safety: reentrant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/result.h"
#include "render/mesh.h"
#include "render/scene.h"

namespace wallsync::render {

// Generous for a wall's model, yet it bounds the memory one config can ask for.
inline constexpr std::uint64_t kMaxObjFileBytes = std::uint64_t{512} << 20;

// One Mesh per OBJ object/group that has faces, and per material it uses
// (render/obj_materials.h), with that material.
struct ObjModel {
  std::vector<Mesh> meshes;
  std::vector<Material> materials;  // one per mesh
};
Result<ObjModel> load_obj_model(const std::string& path);
Result<std::vector<Mesh>> load_obj_meshes(const std::string& path);
// The model at the origin (one instance per mesh, with its material) under
// one default point light.
Result<Scene> load_obj_scene(const std::string& path);

}  // namespace wallsync::render
