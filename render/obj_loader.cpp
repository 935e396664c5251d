#include "render/obj_loader.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <tuple>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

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
  static const char* const kWhatPlural[3] = {"vertices", "texture coordinates", "normals"};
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
                           std::to_string(count) + " " +
                           (count == 1 ? kWhat[part] : kWhatPlural[part]) + " defined so far)");
    }
  }
  return {};
}

// A coordinate must be a number that stays finite as a float (nan, inf and
// 1e400 would poison every bound, normal and shadow volume downstream).
Status check_coordinate(const std::string& token, const char* what, const std::string& path, int line) {
  char* end = nullptr;
  const double value = std::strtod(token.c_str(), &end);
  if (end != token.c_str() + token.size())
    return obj_error(path, line, std::string(what) + " coordinate '" + token + "' is not a number");
  if (!(std::fabs(value) <= std::numeric_limits<float>::max()))
    return obj_error(path, line, std::string(what) + " coordinate '" + token + "' is not a finite number");
  return {};
}

// Up to `n` coordinates of a v, vt or vn line, each checked.
Status check_coordinates(std::istringstream& ls, int n, const char* what, const std::string& path, int line) {
  std::string token;
  for (int axis = 0; axis < n && ls >> token; ++axis) {
    if (Status s = check_coordinate(token, what, path, line); !s) return s;
  }
  return {};
}

Status validate(const std::string& text, const std::string& path) {
  int counts[3] = {0, 0, 0};  // v, vt, vn
  std::size_t start = 0;
  for (int line = 1; start < text.size(); ++line) {
    std::size_t stop = text.find('\n', start);
    if (stop == std::string::npos) stop = text.size();
    std::istringstream ls(text.substr(start, stop - start));
    start = stop + 1;
    std::string tag;
    if (!(ls >> tag)) continue;
    if (tag == "v") {
      ++counts[0];
      if (Status s = check_coordinates(ls, 3, "vertex", path, line); !s) return s;
    } else if (tag == "vt") {
      ++counts[1];
      if (Status s = check_coordinates(ls, 3, "texture", path, line); !s) return s;
    } else if (tag == "vn") {
      ++counts[2];
      if (Status s = check_coordinates(ls, 3, "normal", path, line); !s) return s;
    } else if (tag == "f") {
      int n = 0;
      for (std::string token; ls >> token; ++n) {
        if (Status s = check_reference(token, counts, path, line); !s) return s;
      }
      if (n < 3) return obj_error(path, line, "face has " + std::to_string(n) + " vertices, expected at least 3");
    }
  }
  return {};
}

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
  Result<std::string> text = read_obj_text(path);
  if (!text) return text.error();
  if (Status s = validate(*text, path); !s) return s.error();
  tinyobj::ObjReaderConfig cfg;
  cfg.triangulate = true;
  cfg.vertex_color = false;
  tinyobj::ObjReader reader;
  // From memory: the file is read once, checked; materials are not used, so
  // no mtllib file is opened either.
  if (!reader.ParseFromString(*text, "", cfg)) {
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
