#include "render/obj_loader.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>
#include <optional>
#include <tuple>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <glm/geometric.hpp>
#include <tiny_obj_loader.h>

#include "render/obj_materials.h"
#include "render/obj_text_check.h"
#include "render/polygon_triangulation.h"

namespace wallsync::render {
namespace {

const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return " (a directory)";
  if (S_ISFIFO(mode)) return " (a FIFO)";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return " (a device)";
  if (S_ISSOCK(mode)) return " (a socket)";
  return "";
}

// Reads the whole file. O_NONBLOCK keeps open() from waiting on a FIFO's
// writer; fstat then refuses anything but a regular file, so /dev/zero or a
// FIFO can't hang the node, and the cap bounds memory even if the file grows.
Result<std::string> read_obj_text(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    return make_error(ErrorCode::kInvalidInput,
                      std::string("cannot open OBJ file: ") + std::strerror(errno), {path, 0, 0});
  }
  struct stat st {};
  std::string text;
  std::optional<Error> failed;
  if (::fstat(fd, &st) != 0) {
    failed = make_error(ErrorCode::kIo,
                        std::string("cannot stat OBJ file: ") + std::strerror(errno), {path, 0, 0});
  } else if (!S_ISREG(st.st_mode)) {
    failed = make_error(ErrorCode::kInvalidInput,
                        std::string("OBJ model path is not a regular file") + file_kind(st.st_mode),
                        {path, 0, 0});
  }
  const auto too_big = [&](std::uint64_t bytes) {
    return make_error(ErrorCode::kInvalidInput,
                      "OBJ file is " + std::to_string(bytes) + " bytes, expected at most " +
                          std::to_string(kMaxObjFileBytes),
                      {path, 0, 0});
  };
  if (!failed && static_cast<std::uint64_t>(st.st_size) > kMaxObjFileBytes)
    failed = too_big(static_cast<std::uint64_t>(st.st_size));
  if (!failed) text.reserve(static_cast<std::size_t>(st.st_size));
  char buffer[1 << 16];
  while (!failed) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      failed =
          make_error(ErrorCode::kIo, std::string("cannot read OBJ file: ") + std::strerror(errno),
                     {path, 0, 0});
    } else if (text.size() + static_cast<std::size_t>(n) > kMaxObjFileBytes) {
      failed = too_big(text.size() + static_cast<std::size_t>(n));
    } else {
      text.append(buffer, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);  // read-only: close can't lose data
  if (failed) return *failed;
  return text;
}

// In double: with coordinates up to kMaxObjPositionMagnitude a cross product
// fits a float, but the sum over a vertex's faces and its squared length don't.
// Only vertices marked in `missing` get one; the others keep the file's.
void compute_normals(Mesh& mesh, const std::vector<std::uint8_t>& missing) {
  std::vector<glm::dvec3> sums(mesh.positions.size(), glm::dvec3(0.0));
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const std::uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    const glm::dvec3 pa(mesh.positions[a]);
    const glm::dvec3 n = glm::cross(glm::dvec3(mesh.positions[b]) - pa, glm::dvec3(mesh.positions[c]) - pa);
    sums[a] += n;
    sums[b] += n;
    sums[c] += n;
  }
  mesh.normals.resize(sums.size());
  for (std::size_t i = 0; i < sums.size(); ++i) {
    if (!missing[i]) continue;
    const double len = glm::length(sums[i]);
    mesh.normals[i] = len > 0.0 ? glm::vec3(sums[i] / len) : glm::vec3(0.0f, 1.0f, 0.0f);
  }
}

// A file's normal as a unit vector (its length carries no meaning, and a long
// one would overflow the shader's float normalize); none for a zero one,
// which has no direction (the shader's normalize would make it NaN).
std::optional<glm::vec3> unit_normal(const std::vector<tinyobj::real_t>& normals, int index) {
  const auto n = static_cast<std::size_t>(index);
  const glm::dvec3 v(normals[3 * n], normals[3 * n + 1], normals[3 * n + 2]);
  const double len = glm::length(v);
  if (!(len > 0.0)) return std::nullopt;
  return glm::vec3(v / len);
}

// Walks the corner counts of every face in file order, restoring the ones
// that tinyobjloader cut to a byte from the counts the text check recorded.
class FaceSizes {
 public:
  explicit FaceSizes(const LargeObjFaces& large) : large_(large) {}
  std::size_t next(unsigned char stored) {
    std::size_t n = stored;
    if (next_large_ < large_.size() && large_[next_large_].first == face_) n = large_[next_large_++].second;
    ++face_;
    return n;
  }

 private:
  const LargeObjFaces& large_;
  std::size_t face_ = 0;
  std::size_t next_large_ = 0;
};

// The shape's faces as triangles, with each triangle's tinyobjloader
// material id (-1: none) in `materials`. tinyobjloader's own triangulation
// splits a concave face wrongly, so it parses untriangulated and we split here.
Result<std::vector<tinyobj::index_t>> triangles_of(const tinyobj::mesh_t& mesh, const tinyobj::attrib_t& attrib,
                                                   FaceSizes& sizes, const std::string& path,
                                                   std::vector<int>& materials) {
  std::vector<tinyobj::index_t> out;
  out.reserve(3 * mesh.indices.size());
  std::vector<glm::dvec3> corners;
  std::size_t at = 0;
  for (std::size_t face = 0; face < mesh.num_face_vertices.size(); ++face) {
    const unsigned char stored = mesh.num_face_vertices[face];
    const std::size_t n = sizes.next(stored);
    if (n < 3 || (n & 0xFF) != stored || n > mesh.indices.size() - at) break;
    const std::size_t before = out.size();
    if (n == 3) {
      out.insert(out.end(), mesh.indices.begin() + std::ptrdiff_t(at), mesh.indices.begin() + std::ptrdiff_t(at + 3));
    } else {
      corners.clear();
      for (std::size_t k = 0; k < n; ++k) {
        const auto v = static_cast<std::size_t>(mesh.indices[at + k].vertex_index);
        corners.emplace_back(attrib.vertices[3 * v], attrib.vertices[3 * v + 1], attrib.vertices[3 * v + 2]);
      }
      for (const std::uint32_t k : triangulate_polygon(corners)) out.push_back(mesh.indices[at + k]);
    }
    const int material = face < mesh.material_ids.size() ? mesh.material_ids[face] : -1;
    materials.insert(materials.end(), (out.size() - before) / 3, material);
    at += n;
  }
  // Only a parse unlike the text check's could get here.
  if (at != mesh.indices.size())
    return make_error(ErrorCode::kInvalidInput, "malformed OBJ file: its faces could not be read back", {path, 0, 0});
  return out;
}

// The triangles of one material as a mesh. Corners share a vertex when they
// share the position and the file normal (or both lack one).
Mesh mesh_of(const std::vector<tinyobj::index_t>& triangles, const std::vector<int>& material_of, int material,
             const tinyobj::attrib_t& attrib) {
  Mesh mesh;
  std::vector<std::uint8_t> missing;  // per vertex: no usable file normal
  std::map<std::tuple<int, int>, std::uint32_t> remap;  // (v, vn or -1 for none) → vertex
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    if (material_of[i / 3] != material) continue;
    const tinyobj::index_t& idx = triangles[i];
    std::optional<glm::vec3> normal;
    if (idx.normal_index >= 0) normal = unit_normal(attrib.normals, idx.normal_index);
    // A zero normal counts as none: the corner shares the computed vertex.
    const auto key = std::make_tuple(idx.vertex_index, normal ? idx.normal_index : -1);
    auto it = remap.find(key);
    if (it == remap.end()) {
      const auto v = static_cast<std::size_t>(idx.vertex_index);
      mesh.positions.emplace_back(attrib.vertices[3 * v], attrib.vertices[3 * v + 1], attrib.vertices[3 * v + 2]);
      mesh.normals.push_back(normal.value_or(glm::vec3(0.0f)));
      missing.push_back(normal ? 0 : 1);
      it = remap.emplace(key, static_cast<std::uint32_t>(mesh.positions.size() - 1)).first;
    }
    mesh.indices.push_back(it->second);
  }
  if (std::find(missing.begin(), missing.end(), 1) != missing.end()) compute_normals(mesh, missing);
  return mesh;
}

}  // namespace

Result<ObjModel> load_obj_model(const std::string& path) {
  Result<std::string> text = read_obj_text(path);
  if (!text) return text.error();
  if (text->rfind("\xEF\xBB\xBF", 0) == 0) text->erase(0, 3);  // a UTF-8 BOM: no part of line 1
  LargeObjFaces large_faces;
  if (Status s = check_obj_text(*text, path, large_faces); !s) return s.error();
  Result<ObjMaterials> library = load_obj_materials(*text, path);
  if (!library) return library.error();
  tinyobj::ObjReaderConfig cfg;
  cfg.triangulate = false;  // see triangles_of
  cfg.vertex_color = false;
  tinyobj::ObjReader reader;
  // From memory: the file is read once, checked; so are its libraries.
  if (!reader.ParseFromString(*text, library->text, cfg)) {
    std::string why = reader.Error();
    while (!why.empty() && why.back() == '\n') why.pop_back();
    for (char& c : why) if (c == '\n') c = ' ';
    return make_error(ErrorCode::kInvalidInput, "malformed OBJ file: " + why, {path, 0, 0});
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const std::vector<tinyobj::material_t>& materials = reader.GetMaterials();
  ObjModel model;
  FaceSizes sizes(large_faces);
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    std::vector<int> material_of;
    Result<std::vector<tinyobj::index_t>> triangles = triangles_of(shape.mesh, attrib, sizes, path, material_of);
    if (!triangles) return triangles.error();
    // One mesh per material the shape uses, in order of first use.
    std::vector<int> used;
    for (const int id : material_of)
      if (std::find(used.begin(), used.end(), id) == used.end()) used.push_back(id);
    for (const int id : used) {
      const bool known = id >= 0 && static_cast<std::size_t>(id) < materials.size();
      Mesh mesh = mesh_of(*triangles, material_of, id, attrib);
      mesh.name = shape.name.empty() ? "obj" + std::to_string(model.meshes.size()) : shape.name;
      if (used.size() > 1 && known) mesh.name += "/" + materials[static_cast<std::size_t>(id)].name;
      model.meshes.push_back(std::move(mesh));
      const auto m = known ? library->by_name.find(materials[static_cast<std::size_t>(id)].name) : library->by_name.end();
      model.materials.push_back(m != library->by_name.end() ? m->second : Material{});
    }
  }
  if (model.meshes.empty()) return make_error(ErrorCode::kInvalidInput, "OBJ file has no faces", {path, 0, 0});
  return model;
}

Result<std::vector<Mesh>> load_obj_meshes(const std::string& path) {
  Result<ObjModel> model = load_obj_model(path);
  if (!model) return model.error();
  return std::move(model->meshes);
}

Result<Scene> load_obj_scene(const std::string& path) {
  Result<ObjModel> model = load_obj_model(path);
  if (!model) return model.error();
  Scene s;
  s.name = path;
  for (std::size_t i = 0; i < model->meshes.size(); ++i) {
    s.meshes.push_back(std::move(model->meshes[i]));
    s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1), glm::mat4(1.0f), model->materials[i]);
  }
  s.lights.push_back(Light{});
  assign_primitive_ids(s);
  return s;
}

}  // namespace wallsync::render
