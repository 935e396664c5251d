// A run's report folder read back for assertions.
// Thread safety: plain values.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cluster_harness.h"

namespace wallsync::integration {

struct RunReport {
  CsvTable frames;   // frames.csv
  CsvTable cluster;  // cluster.csv
  nlohmann::json summary;  // summary.json (null when missing or unparsable)
  std::map<std::string, std::set<std::int64_t>> presented;  // node -> frames
  std::set<std::int64_t> released;  // frames in cluster.csv

  // Frames in `released` that `node` has no row for.
  std::vector<std::int64_t> missing(const std::string& node) const;
  // summary.json events of `kind` for `node`: their frames.
  std::vector<std::int64_t> event_frames(const std::string& kind, const std::string& node) const;
  // Values of a numeric frames.csv column for one node (empty cells skipped).
  std::vector<double> column(const std::string& node, const std::string& name) const;
};

RunReport read_report(const std::string& out_dir);
double median(std::vector<double> v);
// N from the "N frames presented; ..." statistics line of a node's log; empty if absent.
std::optional<std::size_t> frames_presented_in_log(const std::string& out_dir, const std::string& node);

}  // namespace wallsync::integration
