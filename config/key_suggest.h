// "Did you mean" suggestions for misspelt config keys and names.
//
// Edit distance is Levenshtein over bytes (keys are ASCII), with a swap of two
// neighbours as one edit. A candidate is suggested only when it is close
// enough that the suggestion is likely right: at most a third of the longer
// word's length, and at least one edit allowed, case aside; failing that,
// when the word abbreviates it, and no other, part by part, its last parts
// perhaps left out ("eye_sep_m", "res" for "resolution", "at" for "at_s").
// Thread safety: pure functions.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace wallsync::config {

std::size_t edit_distance(std::string_view a, std::string_view b);

// The candidate nearest to `word`, if one is close enough; ties go to the
// first candidate listed.
std::optional<std::string> closest_match(std::string_view word,
                                         const std::vector<std::string_view>& candidates);

// "a, b, c" (at most `limit` names, then "…").
std::string join_names(const std::vector<std::string_view>& names, std::size_t limit = 12);

}  // namespace wallsync::config
