#include "config/key_suggest.h"

#include <gtest/gtest.h>

namespace wallsync::config {
namespace {

TEST(KeySuggestTest, EditDistanceCountsInsertionsDeletionsAndSubstitutions) {
  EXPECT_EQ(edit_distance("", ""), 0u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
  EXPECT_EQ(edit_distance("refresh_hz", "refrsh_hz"), 1u);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
}

TEST(KeySuggestTest, SuggestsTheNearestCloseCandidate) {
  const std::vector<std::string_view> keys = {"refresh_hz", "resolution", "stereo"};
  EXPECT_EQ(closest_match("refrsh_hz", keys), "refresh_hz");
  EXPECT_EQ(closest_match("steroe", keys), "stereo");
}

TEST(KeySuggestTest, ASwapCaseAndAbbreviationsStillGetTheirKey) {
  EXPECT_EQ(edit_distance("sycn", "sync"), 1u);
  EXPECT_EQ(closest_match("sycn", {"cluster", "display", "sync", "scene"}), "sync");
  EXPECT_EQ(closest_match("GL", {"null", "gl"}), "gl");
  EXPECT_EQ(closest_match("at", {"kind", "node", "at_s", "duration_s"}), "at_s");
  EXPECT_EQ(closest_match("eye_sep_m", {"refresh_hz", "eye_separation_m", "stereo"}),
            "eye_separation_m");
  EXPECT_EQ(closest_match("e", {"eye_separation_m"}), std::nullopt);
  EXPECT_EQ(closest_match("res", {"refresh_hz", "resolution", "stereo"}), "resolution");
  EXPECT_EQ(closest_match("swap_p", {"swaplock", "swap_margin_us", "swap_poll_us"}), "swap_poll_us");
  EXPECT_EQ(closest_match("bar_time_ms", {"barrier_timeout_ms", "late_policy"}), "barrier_timeout_ms");
  EXPECT_EQ(closest_match("head", {"window", "headless"}), "headless");
  // Two keys it could shorten: no guess.
  EXPECT_EQ(closest_match("swap", {"swaplock", "swap_margin_us", "swap_poll_us"}), std::nullopt);
  EXPECT_EQ(closest_match("clock", {"name", "clock_offset_ms", "clock_drift_ppm"}), std::nullopt);
}

TEST(KeySuggestTest, FarWordsGetNoSuggestion) {
  EXPECT_EQ(closest_match("colour_depth", {"refresh_hz", "stereo"}), std::nullopt);
  EXPECT_EQ(closest_match("x", {"abc"}), std::nullopt);
}

TEST(KeySuggestTest, JoinStopsAtTheLimit) {
  EXPECT_EQ(join_names({"a", "b", "c"}), "a, b, c");
  EXPECT_EQ(join_names({"a", "b", "c"}, 2), "a, b, …");
}

}  // namespace
}  // namespace wallsync::config
