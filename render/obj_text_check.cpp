#include "render/obj_text_check.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

namespace wallsync::render {
namespace {

Error obj_error(const std::string& path, int line, const std::string& message) {
  return make_error(ErrorCode::kInvalidInput, message, {path, line, 0});
}

// Checks one "v/vt/vn" reference against the element counts so far.
Status check_reference(const std::string& token, const int counts[3], const std::string& path, int line) {
  static const char* const kWhat[3] = {"vertex", "texture coordinate", "normal"};
  static const char* const kWhatPlural[3] = {"vertices", "texture coordinates", "normals"};
  std::vector<std::string> fields;
  for (std::size_t start = 0;;) {
    const std::size_t slash = token.find('/', start);
    fields.push_back(
        token.substr(start, slash == std::string::npos ? std::string::npos : slash - start));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  if (fields[0].empty())
    return obj_error(path, line, "face reference '" + token + "' has no vertex index");
  // v, v/vt, v//vn or v/vt/vn: only a texture index may be left out, between two slashes.
  if (fields.size() > 3 || fields.back().empty())
    return obj_error(
        path, line,
        "face reference '" + token + "' is malformed, expected v, v/vt, v//vn or v/vt/vn");
  for (std::size_t part = 0; part < fields.size(); ++part) {
    const std::string& field = fields[part];
    if (field.empty()) continue;  // "v//vn"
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

// The shortest text that reads back as `limit` (1e18 -> "1e+18").
std::string format_limit(double limit) {
  std::array<char, 32> buffer{};
  const bool is_float = limit == std::numeric_limits<float>::max();
  const auto result = is_float ? std::to_chars(buffer.data(), buffer.data() + buffer.size(), float(limit))
                               : std::to_chars(buffer.data(), buffer.data() + buffer.size(), limit);
  return std::string(buffer.data(), result.ptr);
}

// nan and inf would poison every bound, normal and shadow volume downstream;
// a finite value past `limit` (1e39, or 1e400 that even a double can't hold)
// is "out of range", so the message doesn't call a finite number infinite.
Status check_coordinate(const std::string& token, const char* what, double limit, const std::string& path,
                        int line) {
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(token.c_str(), &end);
  const bool overflowed = errno == ERANGE && std::isinf(value);
  // strtod also reads hexadecimal ("0x10"), which an OBJ reader need not.
  if (end != token.c_str() + token.size() || token.find_first_of("xX") != std::string::npos)
    return obj_error(path, line, std::string(what) + " coordinate '" + token + "' is not a number");
  if (std::isnan(value) || (std::isinf(value) && !overflowed))
    return obj_error(path, line, std::string(what) + " coordinate '" + token + "' is not a finite number");
  if (!(std::fabs(value) <= limit)) {
    return obj_error(path, line,
                     std::string(what) + " coordinate '" + token +
                         "' is out of range (its magnitude must be at most " + format_limit(limit) + ")");
  }
  return {};
}

// The numbers of a v, vt or vn line, each checked; how many there may be is
// in `counts` (tinyobjloader would read a missing one as 0: a vertex somewhere else).
Status check_coordinates(std::istringstream& ls, std::initializer_list<int> counts,
                         const char* what, const char* expected, double limit,
                         const std::string& path, int line) {
  std::string token;
  int axis = 0;
  for (; ls >> token; ++axis) {
    if (Status s = check_coordinate(token, what, limit, path, line); !s) return s;
  }
  if (std::find(counts.begin(), counts.end(), axis) == counts.end())
    return obj_error(path, line,
                     std::string(what) + " has " + std::to_string(axis) + " coordinate" +
                         (axis == 1 ? "" : "s") + ", expected " + expected);
  return {};
}

}  // namespace

Status check_obj_text(std::string& text, const std::string& path, LargeObjFaces& large) {
  int counts[3] = {0, 0, 0};  // v, vt, vn
  std::size_t faces = 0;
  std::size_t start = 0;
  for (int line = 1; start < text.size(); ++line) {
    std::size_t stop = text.find('\n', start);
    if (stop == std::string::npos) stop = text.size();
    // A '#' starts a comment, after the numbers too ("f 1 2 3 # quad").
    std::string content = text.substr(start, stop - start);
    const std::size_t hash = content.find('#');
    if (hash != std::string::npos) content.resize(hash);
    std::istringstream ls(content);
    std::string tag;
    if (ls >> tag && hash != std::string::npos && (tag == "v" || tag == "vt" || tag == "vn" || tag == "f")) {
      // tinyobjloader would read it as one more number: blanked, the lines keep their numbers.
      std::fill(text.begin() + static_cast<std::ptrdiff_t>(start + hash),
                text.begin() + static_cast<std::ptrdiff_t>(stop), ' ');
    }
    start = stop + 1;
    if (tag.empty()) continue;
    if (tag == "v") {
      ++counts[0];
      // x y z, then a weight w or a colour r g b (an extension many exporters write).
      if (Status s =
              check_coordinates(ls, {3, 4, 6}, "vertex", "3 (x y z), 4 (then w) or 6 (then r g b)",
                                kMaxObjPositionMagnitude, path, line);
          !s)
        return s;
    } else if (tag == "vt") {
      ++counts[1];
      if (Status s = check_coordinates(ls, {1, 2, 3}, "texture", "1 to 3", kMaxObjTextureMagnitude,
                                       path, line);
          !s)
        return s;
    } else if (tag == "vn") {
      ++counts[2];
      if (Status s = check_coordinates(ls, {3}, "normal", "3", kMaxObjNormalMagnitude, path, line);
          !s)
        return s;
    } else if (tag == "f") {
      std::size_t n = 0;
      for (std::string token; ls >> token; ++n) {
        if (Status s = check_reference(token, counts, path, line); !s) return s;
      }
      if (n < 3) return obj_error(path, line, "face has " + std::to_string(n) + " vertices, expected at least 3");
      if (n > 255) large.emplace_back(faces, n);
      ++faces;
    }
  }
  return {};
}

}  // namespace wallsync::render
