#include "report_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>

namespace wallsync::integration {

RunReport read_report(const std::string& out_dir) {
  RunReport r;
  r.frames = read_csv(out_dir + "/frames.csv");
  r.cluster = read_csv(out_dir + "/cluster.csv");
  for (const auto& row : r.frames.rows) {
    r.presented[row.at("node")].insert(std::strtoll(row.at("frame").c_str(), nullptr, 10));
  }
  for (const auto& row : r.cluster.rows) {
    r.released.insert(std::strtoll(row.at("frame").c_str(), nullptr, 10));
  }
  std::ifstream in(out_dir + "/summary.json");
  if (in) {
    r.summary = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (r.summary.is_discarded()) {
      ADD_FAILURE() << out_dir << "/summary.json does not parse";
      r.summary = nullptr;
    }
  }
  return r;
}

std::vector<std::int64_t> RunReport::missing(const std::string& node) const {
  std::vector<std::int64_t> out;
  const auto it = presented.find(node);
  for (const std::int64_t f : released) {
    if (it == presented.end() || !it->second.count(f)) out.push_back(f);
  }
  return out;
}

std::vector<std::int64_t> RunReport::event_frames(const std::string& kind,
                                                  const std::string& node) const {
  std::vector<std::int64_t> out;
  if (!summary.is_object()) return out;
  const auto& events = summary["cluster"]["events"];
  if (!events.is_array()) return out;
  for (const auto& e : events) {
    if (e.value("kind", "") == kind && e["node"].is_string() && e["node"] == node) {
      out.push_back(e.value("frame", std::int64_t{-1}));
    }
  }
  return out;
}

std::vector<double> RunReport::column(const std::string& node, const std::string& name) const {
  std::vector<double> out;
  for (const auto& row : frames.rows) {
    if (row.at("node") != node) continue;
    const std::string& cell = row.at(name);
    if (!cell.empty()) out.push_back(std::strtod(cell.c_str(), nullptr));
  }
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::optional<std::size_t> frames_presented_in_log(const std::string& out_dir, const std::string& node) {
  // Its statistics line: "node 'NAME': N frames presented; wake-up error ...".
  const std::string log = read_file(out_dir + "/logs/" + node + ".log");
  const std::string prefix = "node '" + node + "': ";
  const auto at = log.rfind(" frames presented; ");
  if (at == std::string::npos) return std::nullopt;
  const auto from = log.rfind(prefix, at);
  if (from == std::string::npos) return std::nullopt;
  const std::string count = log.substr(from + prefix.size(), at - from - prefix.size());
  if (count.empty() || count.find_first_not_of("0123456789") != std::string::npos)
    return std::nullopt;
  return static_cast<std::size_t>(std::stoul(count));
}

}  // namespace wallsync::integration
