// The materials of an OBJ model: its `mtllib` files, read and checked.
//
// Each `mtllib` name is a file relative to the OBJ's folder (as exporters
// write it); several may follow one `mtllib`, or one name with spaces. Of each `newmtl` material, Kd
// (diffuse), Ks (specular) and Ns (shininess) are kept; a key it lacks keeps
// the default Material's value. Textures, transparency and the other keys
// are ignored, and so is what follows a `#` on a line. Errors, each at
// FILE:LINE: a library that cannot be read (at its `mtllib` line), Kd or Ks
// not one or three numbers in [0, 1000], Ns not a number in [0, 10000], and,
// in an OBJ that names libraries, a `usemtl` naming a material none of them
// defines, or one that only a later `mtllib` defines. An OBJ without `mtllib`
// keeps the default material whatever its `usemtl` lines say: such files are
// often passed on without their library.
// Thread safety: reentrant.
#pragma once

#include <map>
#include <string>

#include "config/result.h"
#include "render/mesh.h"

namespace wallsync::render {

// A library file is at most this large: a material takes a few lines.
inline constexpr std::size_t kMaxMtlFileBytes = std::size_t{16} << 20;
inline constexpr double kMaxShininess = 10000.0;
inline constexpr double kMaxMaterialColour = 1000.0;  // as a light's colour

struct ObjMaterials {
  std::string text;  // every library's text, in order, without BOM and comments (for tinyobjloader)
  std::map<std::string, Material> by_name;   // the first definition of a name wins
  bool named_libraries = false;              // the OBJ has an `mtllib` line
};

// Reads and checks the libraries `obj_text` (the contents of `obj_path`) names.
Result<ObjMaterials> load_obj_materials(const std::string& obj_text, const std::string& obj_path);

}  // namespace wallsync::render
