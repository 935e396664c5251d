#include "render/obj_materials.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <fstream>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

namespace wallsync::render {
namespace {

namespace fs = std::filesystem;

const std::string kUtf8Bom = "\xEF\xBB\xBF";  // some editors start a text file with it

Error at(const std::string& path, int line, const std::string& message) {
  return make_error(ErrorCode::kInvalidInput, message, {path, line, 0});
}

// Whether the line at `at` starts (after blanks) with one of `tags` and a blank:
// an OBJ is mostly v and f lines, which the material scan need not copy.
bool starts_with_tag(const std::string& text, std::size_t at, std::initializer_list<std::string_view> tags) {
  at = text.find_first_not_of(" \t", at);
  if (at == std::string::npos) return false;
  for (const std::string_view tag : tags) {
    const std::size_t end = at + tag.size();
    // The tag alone on its line counts too: "usemtl" with no name is an error, not nothing.
    if (text.compare(at, tag.size(), tag) == 0 &&
        (end == text.size() || std::string_view(" \t\r\n").find(text[end]) != std::string_view::npos))
      return true;
  }
  return false;
}

// Calls f(line number, tag, rest of the line as a stream) for each line with
// a tag (only those starting with one of `only`, when given); `cleaned` (if
// given) gets the text without its BOM and comments.
template <typename F>
Status for_each_line(const std::string& text, F&& f, std::string* cleaned = nullptr,
                     std::initializer_list<std::string_view> only = {}) {
  std::size_t start = text.rfind(kUtf8Bom, 0) == 0 ? kUtf8Bom.size() : 0;
  for (int line = 1; start < text.size(); ++line) {
    std::size_t stop = text.find('\n', start);
    if (stop == std::string::npos) stop = text.size();
    if (only.size() > 0 && !starts_with_tag(text, start, only)) {
      start = stop + 1;
      continue;
    }
    std::string body = text.substr(start, stop - start);
    if (const std::size_t hash = body.find('#'); hash != std::string::npos) body.erase(hash);  // a comment
    if (cleaned != nullptr) *cleaned += body + '\n';
    std::istringstream ls(body);
    start = stop + 1;
    std::string tag;
    if (!(ls >> tag)) continue;
    if (Status s = f(line, tag, ls); !s) return s;
  }
  return {};
}

bool number(const std::string& token, double& value) {
  char* end = nullptr;
  value = std::strtod(token.c_str(), &end);
  return end == token.c_str() + token.size() && std::isfinite(value);
}

// The one material name of a newmtl or usemtl line. tinyobjloader reads a
// name with spaces one way in newmtl and another in usemtl: refused.
Status one_name(std::istringstream& ls, const char* tag, const std::string& path, int line, std::string& name) {
  if (!(ls >> name)) return at(path, line, std::string(tag) + " has no material name");
  std::string more;
  if (ls >> more) return at(path, line, std::string(tag) + " material name '" + name + " " + more +
                                            "...' has spaces, which are not supported");
  return {};
}

// "Kd r g b" or "Kd r" (g = b = r, as the format allows).
Status colour(std::istringstream& ls, const char* key, const std::string& path, int line, glm::vec3& out) {
  std::vector<double> v;
  for (std::string token; ls >> token;) {
    double x = 0.0;
    if (!number(token, x) || x < 0.0 || x > kMaxMaterialColour)
      return at(path, line, std::string(key) + " value '" + token + "' is not a number in [0, 1000]");
    v.push_back(x);
  }
  if (v.size() != 1 && v.size() != 3)
    return at(path, line, std::string(key) + " has " + std::to_string(v.size()) + " values, expected 1 or 3");
  if (v.size() == 1) v.assign(3, v[0]);
  out = glm::vec3(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
  return {};
}

Status parse_library(const std::string& text, const std::string& path, ObjMaterials& out) {
  std::string current;  // empty before the first newmtl
  bool first = false;   // the first definition of its name: only that one counts, as in tinyobjloader
  Material repeated;    // a later one is still checked
  return for_each_line(text, [&](int line, const std::string& tag, std::istringstream& ls) -> Status {
    if (tag == "newmtl") {
      if (Status s = one_name(ls, "newmtl", path, line, current); !s) return s;
      first = out.by_name.try_emplace(current, Material{}).second;
      return {};
    }
    if (tag != "Kd" && tag != "Ks" && tag != "Ns") return {};
    if (current.empty()) return at(path, line, tag + " comes before any newmtl");
    Material& m = first ? out.by_name[current] : repeated;
    if (tag == "Ns") {
      std::string token;
      double ns = 0.0;
      if (!(ls >> token) || !number(token, ns) || ns < 0.0 || ns > kMaxShininess)
        return at(path, line, "Ns '" + token + "' is not a number in [0, 10000]");
      if (std::string more; ls >> more) return at(path, line, "Ns has more than one value");
      m.shininess = static_cast<float>(std::max(ns, 1.0));  // 0 would light every angle alike
      return {};
    }
    return colour(ls, tag.c_str(), path, line, tag == "Kd" ? m.diffuse : m.specular);
  }, &out.text);  // tinyobjloader reads the library without them too
}

Result<std::string> read_library(const fs::path& file) {
  std::error_code ec;
  const auto status = fs::status(file, ec);
  if (ec) return make_error(ErrorCode::kInvalidInput, ec.message());
  if (!fs::is_regular_file(status)) return make_error(ErrorCode::kInvalidInput, "not a regular file");
  const auto size = fs::file_size(file, ec);
  if (ec) return make_error(ErrorCode::kInvalidInput, ec.message());
  if (size > kMaxMtlFileBytes)
    return make_error(ErrorCode::kInvalidInput, std::to_string(size) + " bytes, expected at most " +
                                                    std::to_string(kMaxMtlFileBytes));
  std::ifstream in(file, std::ios::binary);  // its BOM, if any, is left to the line reader
  std::ostringstream text;
  text << in.rdbuf();
  if (!in && !in.eof()) return make_error(ErrorCode::kInvalidInput, std::strerror(errno));
  if (text.str().find('\0') != std::string::npos)
    return make_error(ErrorCode::kInvalidInput, "it holds a NUL byte, expected a text file");
  return text.str();
}

}  // namespace

Result<ObjMaterials> load_obj_materials(const std::string& obj_text, const std::string& obj_path) {
  ObjMaterials out;
  const fs::path folder = fs::path(obj_path).parent_path();
  struct Use {
    std::string name;
    int line = 0;
    bool defined_above = false;  // by a library named above it (tinyobjloader reads them in order)
  };
  std::vector<Use> uses;
  Status read = for_each_line(obj_text, [&](int line, const std::string& tag, std::istringstream& ls) -> Status {
    if (tag == "usemtl") {
      std::string name;
      if (Status s = one_name(ls, "usemtl", obj_path, line, name); !s) return s;
      uses.push_back({name, line, out.by_name.count(name) > 0});
      return {};
    }
    if (tag != "mtllib") return {};
    out.named_libraries = true;
    // Several names, or one with spaces (exporters write the file's name as it is).
    std::vector<std::string> names;
    for (std::string name; ls >> name;) names.push_back(name);
    if (names.empty()) return at(obj_path, line, "mtllib names no material library file");
    std::string whole;
    for (const auto& n : names) whole += (whole.empty() ? "" : " ") + n;
    std::error_code ec;
    if (names.size() > 1 && fs::is_regular_file(folder / whole, ec)) names = {whole};
    for (const std::string& name : names) {
      const fs::path file = folder / name;
      Result<std::string> text = read_library(file);
      if (!text) return at(obj_path, line, "cannot read material library '" + file.string() + "': " +
                                               text.error().message);
      if (Status s = parse_library(*text, file.string(), out); !s) return s;
    }
    return {};
  }, nullptr, {"mtllib", "usemtl"});
  if (!read) return read.error();
  if (!out.named_libraries) return out;
  for (const Use& u : uses) {
    if (out.by_name.count(u.name) == 0)
      return at(obj_path, u.line, "usemtl '" + u.name + "' names a material no mtllib file defines");
    if (!u.defined_above)
      return at(obj_path, u.line, "usemtl '" + u.name + "' comes before the mtllib line that defines it");
  }
  return out;
}

}  // namespace wallsync::render
