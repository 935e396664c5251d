#include "config/key_suggest.h"

#include <algorithm>
#include <cctype>
#include <numeric>

namespace wallsync::config {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  // Three rows (a swap of two neighbours is one edit: "sycn" is "sync" mistyped); keys are short.
  std::vector<std::size_t> before(b.size() + 1), prev(b.size() + 1), cur(b.size() + 1);
  std::iota(prev.begin(), prev.end(), std::size_t{0});
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t substitute = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, substitute});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        cur[j] = std::min(cur[j], before[j - 2] + 1);
    }
    std::swap(before, prev);
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::vector<std::string_view> parts(std::string_view s) {
  std::vector<std::string_view> out;
  for (std::size_t start = 0;;) {
    const std::size_t at = s.find('_', start);
    out.push_back(
        s.substr(start, at == std::string_view::npos ? std::string_view::npos : at - start));
    if (at == std::string_view::npos) return out;
    start = at + 1;
  }
}

// `word` shortens `key`: each of its parts begins the key's part there, the
// key's last parts may be left out ("eye_sep_m" for "eye_separation_m",
// "res" for "resolution", "swap_p" for "swap_poll_us").
bool abbreviates(std::string_view word, std::string_view key) {
  if (word.size() < 2 || word.size() >= key.size()) return false;
  const auto w = parts(word), k = parts(key);
  if (w.size() > k.size()) return false;
  for (std::size_t i = 0; i < w.size(); ++i)
    if (w[i].empty() || k[i].substr(0, w[i].size()) != w[i]) return false;
  return true;
}

}  // namespace

std::optional<std::string> closest_match(std::string_view word,
                                         const std::vector<std::string_view>& candidates) {
  // Case does not count ("GL" is "gl").
  const std::string w = lower(word);
  std::optional<std::string> best;
  std::size_t best_distance = 0;
  for (std::string_view c : candidates) {
    const std::size_t d = edit_distance(w, lower(c));
    const std::size_t allowed = std::max<std::size_t>(1, std::max(word.size(), c.size()) / 3);
    if (d > allowed) continue;
    if (!best || d < best_distance) {
      best = std::string(c);
      best_distance = d;
    }
  }
  if (best) return best;
  // An abbreviation of two keys ("swap": swap_margin_us, swap_poll_us) suggests neither.
  std::optional<std::string> only;
  for (std::string_view c : candidates) {
    if (!abbreviates(w, lower(c))) continue;
    if (only) return std::nullopt;
    only = std::string(c);
  }
  return only;
}

std::string join_names(const std::vector<std::string_view>& names, std::size_t limit) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i == limit) {
      out += ", …";
      break;
    }
    if (i > 0) out += ", ";
    out += names[i];
  }
  return out;
}

}  // namespace wallsync::config
