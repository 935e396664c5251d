// Loads and validates a cluster config file (TOML) into an immutable Config.
//
// Every failure is one Error whose `where` names file, line and column of the
// offending key or value, and whose message reads "<what is wrong>, expected
// <what>". Unknown keys get a "did you mean" suggestion. Never throws, never
// aborts on any input bytes.
// Thread safety: reentrant.
#pragma once

#include <string>
#include <string_view>

#include "config/config.h"
#include "config/result.h"

namespace wallsync::config {

// Reads `path` and validates it, and that scene.model is a regular file (or,
// where some node runs on another machine, absent here).
Result<Config> load_config(const std::string& path);

// An address in 127.0.0.0/8 or ::1 (or v4-mapped 127/8), or the name
// localhost in any case: the rule for "this machine" everywhere (a node
// started locally, a master that may listen without a token).
bool is_loopback(const std::string& host);

// Validates TOML text as if it had been read from `source_name`.
Result<Config> parse_config(std::string_view text, const std::string& source_name);

}  // namespace wallsync::config
