// Shared fixture text for the loader tests: a minimal valid config whose line
// numbers the tests rely on, and helpers to edit it and read its error.
#pragma once

#include <string>

#include "config/config_loader.h"

namespace wallsync::config::testing_util {

// Line numbers below refer to this text: replace_line keeps them stable.
inline constexpr const char* kBase = R"([cluster]
name = "t"

[display]
refresh_hz = 60.0
resolution = [480, 270]

[wall]
rows = 1
columns = 2

[[node]]
name = "a"
tiles = ["r0c0"]

[[node]]
name = "b"
tiles = ["r0c1"]
)";

// `base` with line `n` (1-based) replaced by `text`; a multi-line `text`
// shifts the lines after it.
inline std::string replace_line(std::string base, int n, const std::string& text) {
  std::size_t begin = 0;
  for (int i = 1; i < n; ++i) begin = base.find('\n', begin) + 1;
  const std::size_t end = base.find('\n', begin);
  return base.replace(begin, end - begin, text);
}

inline std::string error_of(const std::string& text) {
  const Result<Config> cfg = parse_config(text, "t.toml");
  if (cfg.ok()) return "(no error)";
  return cfg.error().to_string();
}

}  // namespace wallsync::config::testing_util
