// TOML → Config: byte checks, toml++ parsing, the section readers, then the
// rules that span sections (tiles on nodes, eye placement, authentication).
#include "config/config_loader.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <map>
#include <optional>

#include <glm/geometric.hpp>

#include "config/key_suggest.h"
#include "config/section_readers.h"
#include "config/text_check.h"
#include "config/toml_reader.h"
#include "config/wall_geometry.h"

namespace wallsync::config {

namespace {

// Config files are small; anything bigger is the wrong file.
constexpr std::size_t kMaxConfigBytes = 16u << 20;

void assign_tiles(TableReader& root, Config& cfg, const NameRefs& refs) {
  Diagnostics& diag = root.diag();
  std::vector<std::string_view> tile_names;
  for (const TileConfig& tile : cfg.wall.tiles) tile_names.push_back(tile.name);
  std::vector<int> owner(cfg.wall.tiles.size(), -1);
  std::map<std::string, std::size_t> node_index;
  for (std::size_t n = 0; n < cfg.nodes.size(); ++n) {
    NodeConfig& node = cfg.nodes[n];
    const auto [it, fresh] = node_index.emplace(node.name, n);
    if (!fresh) {
      diag.add(node.where, "node name '" + node.name + "' is already used by node[" +
                               std::to_string(it->second) + "] at line " +
                               std::to_string(cfg.nodes[it->second].where.line) +
                               ", expected unique node names");
    }
    for (const LocatedString& name : refs.node_tiles[n]) {
      const auto id = cfg.find_tile(name.text);
      if (!id) {
        std::string message = "node[" + std::to_string(n) + "].tiles names '" + name.text +
                              "', which is not a tile of the wall";
        if (auto best = closest_match(name.text, tile_names)) {
          message += " (did you mean '" + *best + "'?)";
        }
        diag.add(name.where, message + ", expected one of " + join_names(tile_names));
        continue;
      }
      int& who = owner[id->value];
      if (who == static_cast<int>(n)) {
        diag.add(name.where, "tile '" + name.text + "' is listed twice for node '" + node.name +
                                 "', expected each tile once");
      } else if (who >= 0) {
        diag.add(name.where, "tile '" + name.text + "' is already driven by node '" +
                                 cfg.nodes[static_cast<std::size_t>(who)].name +
                                 "', expected each tile on exactly one node");
      } else {
        who = static_cast<int>(n);
        node.tiles.push_back(*id);
      }
    }
  }
  for (std::size_t t = 0; t < owner.size(); ++t) {
    if (owner[t] < 0 && diag.empty()) {
      const TileConfig& tile = cfg.wall.tiles[t];
      diag.add(tile.where,
               "tile '" + tile.name +
                   "' is not driven by any node, expected it in the tiles of a [[node]]");
    }
  }
  for (std::size_t f = 0; f < refs.fault_nodes.size(); ++f) {
    const LocatedString& name = refs.fault_nodes[f];
    const auto id = cfg.find_node(name.text);
    if (id) {
      cfg.simulation.faults[f].node = *id;
    } else {
      diag.add(name.where, "simulation.fault[" + std::to_string(f) + "].node = \"" + name.text +
                               "\" is not a node, expected the name of a [[node]]");
    }
  }
}

// Kooima's frusta need every eye strictly in front of every screen.
void check_eye(TableReader& root, const Config& cfg) {
  const glm::dvec3 half = cfg.viewer.right * (cfg.display.eye_separation_m * 0.5);
  std::vector<std::pair<glm::dvec3, const char*>> eyes{{cfg.viewer.eye_m, "viewer.eye_m"}};
  if (cfg.display.stereo == StereoMode::kQuad) {
    eyes.emplace_back(cfg.viewer.eye_m - half,
                      "the left eye (viewer.eye_m less half the eye separation)");
    eyes.emplace_back(cfg.viewer.eye_m + half,
                      "the right eye (viewer.eye_m plus half the eye separation)");
  }
  SourceLocation where = root.diag().start();
  if (const toml::table* viewer = root.table("viewer")) {
    where = root.diag().at(viewer->source());
    if (const toml::node* eye = viewer->get("eye_m")) where = root.diag().at(eye->source());
  }
  for (const TileConfig& tile : cfg.wall.tiles) {
    const glm::dvec3 normal = glm::normalize(glm::cross(tile.pb - tile.pa, tile.pc - tile.pa));
    for (const auto& [eye, which] : eyes) {
      const double distance = glm::dot(eye - tile.pa, normal);
      if (!(distance > 1e-9)) {
        char metres[32];  // a computed distance: six digits, not a float's every digit
        std::snprintf(metres, sizeof metres, "%.6g", distance);
        root.diag().add(where, std::string(which) + " is behind or in the plane of tile '" +
                                   tile.name + "' (" + metres +
                                   " m from it), expected every eye in front of every tile");
        return;
      }
    }
  }
}

Result<Config> build_config(const toml::table& table, const std::string& source) {
  Diagnostics diag(source);
  TableReader root(table, "", diag,
                   {"cluster", "display", "wall", "viewer", "sync", "node", "scene", "render",
                    "report", "simulation"});
  Config cfg;
  cfg.source_path = source;
  NameRefs refs;
  read_cluster(root, cfg.cluster);
  read_display(root, cfg.display);
  read_wall(root, cfg.display, cfg.wall);
  read_viewer(root, cfg.viewer);
  read_sync(root, cfg.sync);
  read_nodes(root, cfg.nodes, refs);
  read_scene(root, source, cfg.scene);
  read_render(root, cfg.render);
  read_report(root, cfg.report);
  read_simulation(root, cfg.simulation, refs);
  if (!diag.empty()) return diag.first();

  if (cfg.wall.is_grid) {
    const auto [width_px, height_px] = grid_canvas_size_px(cfg.wall, cfg.display);
    if (!(width_px <= kMaxCanvasPx && height_px <= kMaxCanvasPx)) {
      const toml::node* bezel = table.at_path("wall.bezel_m").node();
      const toml::node* at = bezel ? bezel : table.at_path("wall").node();
      diag.add(root.diag().at(at->source()),
               "the wall canvas would be " + format_number(std::round(width_px)) + " x " +
                   format_number(std::round(height_px)) +
                   " px (tiles and bezels at the tiles' pixel density), expected at most " +
                   std::to_string(kMaxCanvasPx) + " px per side");
      return diag.first();
    }
    layout_grid(cfg.wall, cfg.display);
    for (TileConfig& tile : cfg.wall.tiles) tile.where = root.where("wall");
  } else {
    layout_canvas(cfg.wall, cfg.display);
    // A tile placed near the limit reaches past it by its own size.
    for (std::size_t i = 0;
         cfg.wall.canvas_width_px > kMaxCanvasPx || cfg.wall.canvas_height_px > kMaxCanvasPx; ++i) {
      const TileConfig& t = cfg.wall.tiles[i];
      const std::int64_t right = t.canvas_x_px + cfg.display.width_px;
      const std::int64_t bottom = t.canvas_y_px + cfg.display.height_px;
      if (right <= kMaxCanvasPx && bottom <= kMaxCanvasPx) continue;
      const std::string tile = "wall.tile[" + std::to_string(i) + "]";
      const toml::node* at = table.at_path(tile + ".canvas_px").node();
      diag.add(at ? root.diag().at(at->source()) : t.where,
               (at ? tile + ".canvas_px puts"
                   : tile + ", placed after the tile before it (no canvas_px), puts") +
                   " the tile's far corner at (" + std::to_string(right) + ", " +
                   std::to_string(bottom) + ") px, expected the canvas at most " +
                   std::to_string(kMaxCanvasPx) + " px per side");
      return diag.first();
    }
  }
  assign_tiles(root, cfg, refs);
  check_eye(root, cfg);
  if (diag.empty()) {
    // The geometry's own preconditions, as a backstop for what the checks above miss.
    if (Status views = validate_views(cfg); !views.ok()) return views.error();
  }
  if (!is_loopback(cfg.cluster.master_host) && cfg.cluster.token.empty()) {
    diag.add(root.diag().at(table.at_path("cluster.master_host").node()->source()),
             "cluster.master_host = \"" + cfg.cluster.master_host +
                 "\" is reachable from the network but cluster.token is empty, expected a "
                 "token (or a loopback master_host)");
  }
  // Nodes connect to master_host: from another machine a loopback address is the node itself.
  if (is_loopback(cfg.cluster.master_host)) {
    for (std::size_t n = 0; n < cfg.nodes.size(); ++n) {
      const std::string& host = cfg.nodes[n].host;
      if (is_loopback(host)) continue;
      const std::string path = "node[" + std::to_string(n) + "].host";
      diag.add(root.diag().at(table.at_path(path).node()->source()),
               path + " = \"" + host + "\" is another machine but cluster.master_host = \"" +
                   cfg.cluster.master_host +
                   "\" is loopback, expected a master_host that the node can reach");
      break;
    }
  }
  if (!diag.empty()) return diag.first();
  return cfg;
}

}  // namespace

// An address in 127.0.0.0/8 or ::1 (or v4-mapped 127/8), or the name localhost:
// parsed, not matched by prefix, so "127.evil.com" is a name like any other.
bool is_loopback(const std::string& host) {
  std::string lower = host;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "localhost") return true;
  in_addr v4{};  // inet_aton, as the resolver reads numbers: "127.1" is 127.0.0.1
  if (inet_aton(host.c_str(), &v4) != 0) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, host.c_str(), &v6) != 1) return false;
  if (IN6_IS_ADDR_LOOPBACK(&v6)) return true;
  return IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127;
}

Result<Config> parse_config(std::string_view text, const std::string& source_name) {
  // Nothing may escape this boundary: toml++ throws, and so can allocation.
  try {
    if (auto bad = check_text(text, source_name)) return *bad;
    if (auto bad = check_key_depth(text, source_name)) return *bad;
    toml::table table;
    try {
      table = toml::parse(text, source_name);
    } catch (const toml::parse_error& e) {
      Diagnostics diag(source_name);
      std::string what(e.description());
      if (what.find("expected") == std::string::npos) what += ", expected valid TOML";
      diag.add(diag.at(e.source()), "invalid TOML: " + what);
      return diag.first();
    }
    return build_config(table, source_name);
  } catch (const std::exception& e) {
    return make_error(ErrorCode::kInvalidInput,
                      std::string("cannot read config (") + e.what() + "), expected a valid config",
                      {source_name, 0, 0});
  } catch (...) {
    return make_error(ErrorCode::kInvalidInput, "cannot read config, expected a valid config",
                      {source_name, 0, 0});
  }
}

namespace {

// The model is read by the nodes. Something that is not a regular file (a
// folder, a FIFO, a device) is wrong anywhere; a missing one only where
// every node runs on this machine (others read their own copy). Here, not in
// parse_config: text parsed as if from a file touches no file system.
std::optional<Error> check_model_file(const Config& cfg) {
  if (cfg.scene.model_path.empty()) return std::nullopt;
  std::error_code ec;
  const auto status = std::filesystem::status(cfg.scene.model_path, ec);
  const bool exists = std::filesystem::exists(status);
  if (exists && std::filesystem::is_regular_file(status)) return std::nullopt;
  bool all_local = true;
  for (const NodeConfig& n : cfg.nodes) all_local = all_local && (n.host.empty() || is_loopback(n.host));
  if (!exists && !all_local) return std::nullopt;
  const bool absent = !ec || ec == std::errc::no_such_file_or_directory || ec == std::errc::not_a_directory;
  const std::string what = exists ? "is not a regular file"
                           : absent ? "does not exist"
                                    : "cannot be looked at (" + ec.message() + ")";
  return make_error(ErrorCode::kInvalidInput,
                    "scene.model = \"" + cfg.scene.model_path + "\" " + what +
                        ", expected a Wavefront OBJ file",
                    cfg.scene.model_where);
}

}  // namespace

Result<Config> load_config(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return make_error(ErrorCode::kInvalidInput, "is a directory, expected a TOML config file",
                      {path, 0, 0});
  }
  // Non-blocking open: a FIFO nobody writes to would block open() for ever;
  // opened so, it reads as empty. Reads block again (a pipe with a writer).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd >= 0) ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  std::FILE* file = fd >= 0 ? ::fdopen(fd, "rb") : nullptr;
  if (fd >= 0 && !file) ::close(fd);
  if (!file) {
    return make_error(ErrorCode::kInvalidInput,
                      std::string("cannot open config: ") + std::strerror(errno) +
                          ", expected a readable TOML file",
                      {path, 0, 0});
  }
  std::string text;
  char buf[65536];
  std::size_t got = 0;
  bool too_big = false;
  while ((got = std::fread(buf, 1, sizeof buf, file)) > 0) {
    text.append(buf, got);
    if (text.size() > kMaxConfigBytes) {
      too_big = true;
      break;
    }
  }
  const bool failed = std::ferror(file) != 0;
  std::fclose(file);
  if (too_big) {
    return make_error(ErrorCode::kInvalidInput,
                      "the file is larger than 16 MiB, expected a TOML cluster config",
                      {path, 0, 0});
  }
  if (failed) {
    return make_error(ErrorCode::kInvalidInput, "cannot read config, expected a readable TOML file",
                      {path, 0, 0});
  }
  Result<Config> cfg = parse_config(text, path);
  if (cfg.ok()) {
    if (auto bad = check_model_file(*cfg)) return *bad;
  }
  return cfg;
}

}  // namespace wallsync::config
