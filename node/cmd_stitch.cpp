// `wallsync-node stitch CONFIG [--in PATTERN] --out FILE.png`: assembles tile
// PNGs ("{tile}" in PATTERN is replaced by each tile's name) into the wall
// canvas with the bezel gaps. "{frame}" in PATTERN's file name picks the
// newest frame every tile has a file of (the node's tiles/frames/ saves);
// when no frame is common, each tile's newest, with a warning naming them.
#include <charconv>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>

#include "config/config_loader.h"
#include "node/commands.h"
#include "render/image.h"
#include "render/stitch.h"

namespace wallsync::node {
namespace {

struct StitchArgs {
  std::string config_path;
  std::string pattern = "{tile}.png";
  std::string out;
};

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

// The frames of which `file_pattern` ("{frame}" in its file name) has a file,
// and that file: "0030" is frame 30 too, and a node's own "30" wins over it.
Result<std::map<std::int64_t, std::string>> frames_on_disk(const std::string& file_pattern) {
  const std::filesystem::path p(file_pattern);
  const std::string name = p.filename().string();
  const std::size_t at = name.find("{frame}");
  if (at == std::string::npos || name.find("{frame}", at + 1) != std::string::npos ||
      p.parent_path().string().find("{frame}") != std::string::npos)
    return make_error(ErrorCode::kInvalidInput, "{frame} must appear once, in the file name", {file_pattern, 0, 0});
  const std::string prefix = name.substr(0, at), suffix = name.substr(at + 7);
  std::map<std::int64_t, std::string> frames;
  std::error_code ec;
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : ".";
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.size() <= prefix.size() + suffix.size() || n.compare(0, prefix.size(), prefix) != 0 ||
        n.compare(n.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    const char* first = n.data() + prefix.size();
    const char* last = n.data() + n.size() - suffix.size();
    std::int64_t f = 0;
    const auto [ptr, err] = std::from_chars(first, last, f);
    if (err != std::errc() || ptr != last || f < 0 || *first == '+') continue;
    const bool padded = last - first > 1 && *first == '0';
    const std::string file = (dir / n).string();
    if (!padded || frames.count(f) == 0) frames[f] = file;
  }
  return frames;
}

// One file per tile for a "{frame}" pattern; `warning` says when they are of different frames.
Result<std::vector<std::string>> pick_frame(const config::Config& c, const std::string& pattern,
                                            std::string& chosen, std::string& warning) {
  std::vector<std::map<std::int64_t, std::string>> per_tile;
  std::map<std::int64_t, std::size_t> tiles_with;
  for (const auto& tile : c.wall.tiles) {
    const std::string file_pattern = replace_all(pattern, "{tile}", tile.name);
    Result<std::map<std::int64_t, std::string>> frames = frames_on_disk(file_pattern);
    if (!frames) return frames.error();
    if (frames->empty())
      return make_error(ErrorCode::kInvalidInput, "no saved frame of tile " + tile.name, {file_pattern, 0, 0});
    for (const auto& [f, file] : *frames) ++tiles_with[f];
    per_tile.push_back(std::move(frames).value());
  }
  std::optional<std::int64_t> common;
  for (const auto& [f, n] : tiles_with)
    if (n == per_tile.size()) common = f;
  std::vector<std::string> files;
  for (std::size_t i = 0; i < per_tile.size(); ++i) {
    const std::int64_t f = common ? *common : per_tile[i].rbegin()->first;
    if (!common) warning += (warning.empty() ? "" : ", ") + c.wall.tiles[i].name + " " + std::to_string(f);
    files.push_back(per_tile[i].at(f));
  }
  chosen = common ? "frame " + std::to_string(*common) : "mixed frames";
  if (!common) warning = "no frame was saved by every tile; each tile's newest: " + warning;
  return files;
}

Result<render::Image> stitch_frame(const config::Config& c, const std::string& pattern, std::string& chosen) {
  std::string warning;
  Result<std::vector<std::string>> files = pick_frame(c, pattern, chosen, warning);
  if (!files) return files.error();
  if (!warning.empty()) std::cerr << "wallsync-node stitch: warning: " << warning << '\n';
  std::vector<render::Image> images;
  for (const std::string& f : *files) {
    Result<render::Image> img = render::read_png(f);
    if (!img) return img.error();
    images.push_back(std::move(img).value());
  }
  return render::stitch_tiles(c, images, {0, 0, 0, 255}, *files);
}

int run_stitch(const StitchArgs& a) {
  Result<config::Config> c = config::load_config(a.config_path);
  if (!c) {
    std::cerr << c.error().to_string() << '\n';
    return 2;
  }
  if (Status s = render::check_tile_pattern(a.pattern); !s) {
    std::cerr << "wallsync-node stitch: " << s.error().to_string() << '\n';
    return exit_status_for(s.error());
  }
  std::string chosen;
  Result<render::Image> wall = a.pattern.find("{frame}") != std::string::npos
                                   ? stitch_frame(*c, a.pattern, chosen)
                                   : render::stitch_tile_files(*c, a.pattern);
  if (!wall) {
    if (wall.error().where.file.empty())
      std::cerr << "wallsync-node stitch: ";  // say who, where no file does
    std::cerr << wall.error().to_string() << '\n';
    return exit_status_for(wall.error());
  }
  if (Status s = render::write_png(*wall, a.out); !s) {
    std::cerr << s.error().to_string() << '\n';
    return exit_status_for(s.error());
  }
  std::cout << "wrote " << a.out << " (" << wall->width << "x" << wall->height
            << (chosen.empty() ? "" : ", " + chosen) << ")\n";
  return 0;
}

}  // namespace

void add_stitch_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<StitchArgs>();
  CLI::App* cmd = app.add_subcommand("stitch", "assemble tile PNGs into the wall canvas, bezel gaps included");
  cmd->add_option("config", args->config_path, "cluster config file (TOML)")->required();
  cmd->add_option("--in", args->pattern, "tile PNG path with {tile} for the tile name (and {frame}: the newest frame every tile has)")->capture_default_str();
  cmd->add_option("--out", args->out, "output PNG file")->required();
  cmd->callback([args, &exit_code] { exit_code = run_stitch(*args); });
}

}  // namespace wallsync::node
