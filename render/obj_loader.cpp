#include "render/obj_loader.h"

#include <charconv>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include <glm/geometric.hpp>
#include <tiny_obj_loader.h>

namespace wallsync::render {
namespace {

Error obj_error(const std::string& path, int line, const std::string& message) {
  return make_error(ErrorCode::kInvalidInput, message, {path, line, 0});
}

// Checks one "v/vt/vn" reference against the element counts so far.
Status check_reference(const std::string& token, const int counts[3], const std::string& path, int line) {
  static const char* const kWhat[3] = {"vertex", "texture coordinate", "normal"};
  std::size_t start = 0;
  for (int part = 0; part < 3 && start <= token.size(); ++part) {
    const std::size_t slash = token.find('/', start);
    const std::string field = token.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
    start = slash == std::string::npos ? token.size() + 1 : slash + 1;
    if (field.empty()) {
      if (part == 0) return obj_error(path, line, "face reference '" + token + "' has no vertex index");
      continue;  // "v//vn" or "v/vt"
    }
    long value = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (ec != std::errc() || end != field.data() + field.size())
      return obj_error(path, line, "face reference '" + token + "' is not an integer index");
    const long count = counts[part];
    const long resolved = value < 0 ? count + value + 1 : value;
    if (value == 0 || resolved < 1 || resolved > count) {
      return obj_error(path, line,
                       std::string(kWhat[part]) + " index " + field + " is out of range (" +
                           std::to_string(count) + " " + kWhat[part] + (count == 1 ? "" : "s") +
                           " defined so far)");
    }
  }
  return {};
}

Status validate_faces(const std::string& path) {
  std::ifstream in(path);
  if (!in) return make_error(ErrorCode::kInvalidInput, "cannot open OBJ file", {path, 0, 0});
  int counts[3] = {0, 0, 0};  // v, vt, vn
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    std::istringstream ls(text);
    std::string tag;
    if (!(ls >> tag)) continue;
    if (tag == "v") ++counts[0];
    else if (tag == "vt") ++counts[1];
    else if (tag == "vn") ++counts[2];
    else if (tag == "f") {
      int n = 0;
      for (std::string token; ls >> token; ++n) {
        if (Status s = check_reference(token, counts, path, line); !s) return s;
      }
      if (n < 3) return obj_error(path, line, "face has " + std::to_string(n) + " vertices, expected at least 3");
    }
  }
  return {};
}

void compute_normals(Mesh& mesh) {
  mesh.normals.assign(mesh.positions.size(), glm::vec3(0.0f));
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const std::uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    const glm::vec3 n = glm::cross(mesh.positions[b] - mesh.positions[a], mesh.positions[c] - mesh.positions[a]);
    mesh.normals[a] += n;
    mesh.normals[b] += n;
    mesh.normals[c] += n;
  }
  for (glm::vec3& n : mesh.normals) {
    const float len = glm::length(n);
    n = len > 0.0f ? n / len : glm::vec3(0.0f, 1.0f, 0.0f);
  }
}

}  // namespace

Result<std::vector<Mesh>> load_obj_meshes(const std::string& path) {
  if (Status s = validate_faces(path); !s) return s.error();
  tinyobj::ObjReaderConfig cfg;
  cfg.triangulate = true;
  cfg.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, cfg)) {
    std::string why = reader.Error();
    while (!why.empty() && why.back() == '\n') why.pop_back();
    for (char& c : why) if (c == '\n') c = ' ';
    return make_error(ErrorCode::kInvalidInput, "malformed OBJ file: " + why, {path, 0, 0});
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  std::vector<Mesh> meshes;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    if (shape.mesh.indices.empty()) continue;
    Mesh mesh;
    mesh.name = shape.name.empty() ? "obj" + std::to_string(meshes.size()) : shape.name;
    bool has_normals = true;
    std::map<std::tuple<int, int>, std::uint32_t> remap;  // (v, vn) → vertex
    for (const tinyobj::index_t& idx : shape.mesh.indices) {
      const auto key = std::make_tuple(idx.vertex_index, idx.normal_index);
      auto it = remap.find(key);
      if (it == remap.end()) {
        const auto v = static_cast<std::size_t>(idx.vertex_index);
        mesh.positions.emplace_back(attrib.vertices[3 * v], attrib.vertices[3 * v + 1], attrib.vertices[3 * v + 2]);
        if (idx.normal_index >= 0) {
          const auto n = static_cast<std::size_t>(idx.normal_index);
          mesh.normals.emplace_back(attrib.normals[3 * n], attrib.normals[3 * n + 1], attrib.normals[3 * n + 2]);
        } else {
          has_normals = false;
          mesh.normals.emplace_back(0.0f);
        }
        it = remap.emplace(key, static_cast<std::uint32_t>(mesh.positions.size() - 1)).first;
      }
      mesh.indices.push_back(it->second);
    }
    if (!has_normals) compute_normals(mesh);
    meshes.push_back(std::move(mesh));
  }
  if (meshes.empty()) return make_error(ErrorCode::kInvalidInput, "OBJ file has no faces", {path, 0, 0});
  return meshes;
}

Result<Scene> load_obj_scene(const std::string& path) {
  Result<std::vector<Mesh>> meshes = load_obj_meshes(path);
  if (!meshes) return meshes.error();
  Scene s;
  s.name = path;
  for (Mesh& m : *meshes) {
    s.meshes.push_back(std::move(m));
    s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1), glm::mat4(1.0f), Material{});
  }
  s.lights.push_back(Light{});
  assign_primitive_ids(s);
  return s;
}

}  // namespace wallsync::render
