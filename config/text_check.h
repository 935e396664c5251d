// What the config loader refuses before toml++ sees the text: bytes that are
// not UTF-8 text, and keys nested deeper than toml++'s stack can take.
// Thread safety: reentrant.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "config/result.h"

namespace wallsync::config {

// Dotted keys and table headers deeper than this are refused: toml++ recurses
// once per level and overflowed the stack near 35,000 levels.
inline constexpr int kMaxKeyDepth = 64;

// An empty file, a NUL byte or invalid UTF-8, at the first bad byte.
std::optional<Error> check_text(std::string_view text, const std::string& source);

// A dotted key (`a.b.c = 1`, inside inline tables too) or a table header
// (`[a.b.c]`) of more than kMaxKeyDepth parts, at the dot past the limit.
// Requires: check_text passed. Dots inside quoted keys, strings and comments
// do not count; malformed TOML is left for toml++ to name.
std::optional<Error> check_key_depth(std::string_view text, const std::string& source);

}  // namespace wallsync::config
