// Random and mutated inputs never crash the loader: every result is either a
// valid Config or exactly one error line with a location and an "expected".
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "config/config_loader.h"

namespace wallsync::config {
namespace {

std::string read_example(const char* name) {
  std::ifstream in(std::string(WALLSYNC_SOURCE_DIR) + "/config/examples/" + name, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// One mutation of `text`: characters TOML gives meaning to, random bytes,
// deletions, duplications and truncations.
std::string mutate(std::string text, std::mt19937_64& rng) {
  static const std::string kSpecial = "[]{}=\",.#\n'\\ -+_0123456789eEinfa\t\x7f\xc3\xff";
  const auto pick = [&](std::size_t n) {
    return n == 0 ? std::size_t{0} : static_cast<std::size_t>(rng() % n);
  };
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t at = pick(text.size() + 1);
    switch (rng() % 6) {
      case 0:
        text.insert(at, 1, kSpecial[pick(kSpecial.size())]);
        break;
      case 1:
        text.insert(at, 1, static_cast<char>(rng() & 0xff));
        break;
      case 2:
        text.erase(at, 1 + pick(8));
        break;
      case 3:
        if (at < text.size()) text[at] = kSpecial[pick(kSpecial.size())];
        break;
      case 4:
        text.insert(at, text.substr(pick(text.size()), 1 + pick(40)));
        break;
      case 5:
        text.resize(at);
        break;
    }
  }
  return text;
}

void expect_one_located_line_or_valid(const std::string& text) {
  const Result<Config> cfg = parse_config(text, "fuzz.toml");
  if (cfg.ok()) {
    // A config that loads keeps the invariants downstream code relies on.
    ASSERT_FALSE(cfg->nodes.empty());
    std::vector<int> owners(cfg->wall.tiles.size(), 0);
    for (const NodeConfig& node : cfg->nodes) {
      ASSERT_FALSE(node.tiles.empty());
      for (TileId t : node.tiles) ++owners.at(t.value);
    }
    for (int n : owners) ASSERT_EQ(n, 1);
    return;
  }
  const std::string line = cfg.error().to_string();
  ASSERT_EQ(line.find('\n'), std::string::npos) << line;
  ASSERT_EQ(line.rfind("fuzz.toml:", 0), 0u) << line;
  ASSERT_NE(line.find(": error: "), std::string::npos) << line;
  ASSERT_NE(line.find("expected"), std::string::npos) << line;
  ASSERT_GE(cfg.error().where.line, 1) << line;
  ASSERT_GE(cfg.error().where.column, 1) << line;
}

TEST(ConfigLoaderFuzzTest, MutatedExamplesNeverCrash) {
  const std::vector<std::string> seeds = {
      read_example("local-2x2.toml"), read_example("local-3x2-bezels-stereo.toml"),
      read_example("cave-3wall.toml"), read_example("one-node-two-tiles.toml")};
  for (const std::string& seed : seeds) ASSERT_FALSE(seed.empty());
  std::mt19937_64 rng(20261213);
  for (int i = 0; i < 4000; ++i) {
    const std::string text = mutate(seeds[static_cast<std::size_t>(i) % seeds.size()], rng);
    SCOPED_TRACE(i);
    expect_one_located_line_or_valid(text);
    if (HasFatalFailure()) return;
  }
}

TEST(ConfigLoaderFuzzTest, RandomBytesNeverCrash) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 2000; ++i) {
    std::string text(static_cast<std::size_t>(rng() % 200), '\0');
    for (char& c : text) c = static_cast<char>(rng() & 0xff);
    SCOPED_TRACE(i);
    expect_one_located_line_or_valid(text);
    if (HasFatalFailure()) return;
  }
}

TEST(ConfigLoaderFuzzTest, DeepNestingIsAnErrorNotAStackOverflow) {
  expect_one_located_line_or_valid("a = " + std::string(100000, '[') + "\n");
  expect_one_located_line_or_valid("a = " + std::string(100000, '{') + "\n");
  expect_one_located_line_or_valid(std::string(100000, '[') + "\n");
}

}  // namespace
}  // namespace wallsync::config
