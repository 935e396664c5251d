// FrameRows: which records count, when a cluster row is complete, and that
// each frame gets at most one row, in frame order.
#include "sync/frame_rows.h"

#include <gtest/gtest.h>

namespace wallsync::sync {
namespace {

using config::NodeId;
constexpr NodeId kA{0}, kB{1};
constexpr Duration kWait = std::chrono::seconds(1);
constexpr Duration kStall = std::chrono::seconds(2);

TimePoint at_ms(std::int64_t ms) { return from_ns(ms * 1'000'000); }

NodeFrameRecord record(std::int64_t frame) {
  NodeFrameRecord r;
  r.frame = FrameNumber{frame};
  r.retrace = frame;
  r.t_present_true_ns = frame * 16'666'667;
  return r;
}

struct Rows {
  explicit Rows(bool swaplock) : rows(FrameRowsOptions{2, swaplock, kWait, kWait, kStall}) {}
  void take(NodeId from, std::int64_t frame) {
    std::vector<NodeFrameRecord> frames;
    rows.take({record(frame)}, from, frames, events);
    taken += frames.size();
  }
  std::vector<ClusterFrameRecord> emit(TimePoint now, bool all = false) {
    std::vector<ClusterFrameRecord> out;
    rows.emit(now, all, out, events);
    return out;
  }
  FrameRows rows;
  std::vector<Event> events;
  std::size_t taken = 0;
};

TEST(FrameRowsTest, ARowIsCompleteWhenEveryNodeItWasReleasedToHasSentItsRecord) {
  Rows r(true);
  r.rows.release(0, {kA, kB}, {}, {});
  r.take(kA, 0);
  EXPECT_TRUE(r.emit(at_ms(1)).empty());
  r.take(kB, 0);
  const auto out = r.emit(at_ms(2));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].nodes_presented, 2u);
}

TEST(FrameRowsTest, OnlyOwedRecordsCountAndTheRestGiveOneEvent) {
  Rows r(true);
  r.rows.release(0, {kA}, {}, {});
  r.take(kA, 0);
  r.take(kA, 0);
  r.take(kA, 5);
  EXPECT_EQ(r.taken, 1u);
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].kind, "bad_record");
}

TEST(FrameRowsTest, ANodeThatLeftIsNotWaitedFor) {
  Rows r(true);
  r.rows.release(0, {kA, kB}, {}, {});
  r.take(kA, 0);
  r.rows.left(kB);
  EXPECT_EQ(r.emit(at_ms(1)).size(), 1u);
}

TEST(FrameRowsTest, ADroppedNodeIsWaitedForUpToTheDroppedWait) {
  Rows r(true);
  r.rows.release(0, {kA}, {kB}, {});  // B was dropped from frame 0
  r.rows.dropped(kB, at_ms(10));
  r.take(kA, 0);
  EXPECT_TRUE(r.emit(at_ms(10) + kWait - std::chrono::nanoseconds(1)).empty());
  EXPECT_EQ(r.rows.wait_ends(at_ms(20)), at_ms(10) + kWait);
  EXPECT_EQ(r.emit(at_ms(10) + kWait).size(), 1u);
}

TEST(FrameRowsTest, WithSwaplockOffARowWaitsForASlowerNodeToReachItsFrame) {
  Rows r(false);
  r.rows.release_one(0, kA);
  r.rows.release_one(0, kB);
  r.take(kA, 0);
  r.rows.release_one(1, kA);
  r.take(kA, 1);
  r.rows.heard(kB, at_ms(5), true);
  r.take(kB, 0);
  const auto first = r.emit(at_ms(6));
  ASSERT_EQ(first.size(), 1u);  // frame 1 waits: B will present it
  EXPECT_EQ(first[0].frame, FrameNumber{0});
  r.rows.release_one(1, kB);
  r.take(kB, 1);
  const auto second = r.emit(at_ms(7));
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].nodes_presented, 2u);
}

TEST(FrameRowsTest, WithSwaplockOffASilentNodeIsNotWaitedForAndItsLaterFramesGetNoSecondRow) {
  Rows r(false);
  r.rows.release_one(0, kA);
  r.rows.release_one(0, kB);
  r.rows.heard(kB, at_ms(0), true);
  for (std::int64_t f = 0; f < 3; ++f) {
    r.take(kA, f);
    r.rows.release_one(f + 1, kA);
  }
  EXPECT_TRUE(r.emit(at_ms(999)).empty());
  const auto out = r.emit(at_ms(1000));
  ASSERT_EQ(out.size(), 3u);  // B hung: frames 0..2 from A alone
  // B wakes up and goes on: it owes its records, but no row comes twice.
  r.rows.heard(kB, at_ms(1500), true);
  r.take(kB, 0);
  r.rows.release_one(1, kB);
  r.take(kB, 1);
  EXPECT_EQ(r.taken, 5u);
  EXPECT_TRUE(r.emit(at_ms(1501)).empty());
}

TEST(FrameRowsTest, WithSwaplockOffANodeGivenItsLastFrameIsNotWaitedForPastIt) {
  Rows r(false);
  r.rows.release_one(0, kA);
  r.rows.release_one(0, kB);
  r.rows.heard(kB, at_ms(0), true);
  r.take(kB, 0);
  r.rows.done(kB);  // its next FrameStart drains it
  r.take(kA, 0);
  r.rows.release_one(1, kA);
  r.take(kA, 1);
  EXPECT_EQ(r.emit(at_ms(1)).size(), 2u);
}

// Swaplock off, A runs on through frames 1 and 2 alone; the rows that come out.
std::vector<ClusterFrameRecord> a_presents_frames_1_and_2(Rows& r) {
  for (std::int64_t f : {1, 2}) {
    r.rows.release_one(f, kA);
    r.take(kA, f);
  }
  return r.emit(at_ms(1));
}

TEST(FrameRowsTest, WithSwaplockOffARowNamesTheNodesThatNeverPresentedItAsLate) {
  // A slow node drained at the end had frames the fast one showed alone:
  // those rows said skew 0, no split, as if the wall had been in step.
  Rows r(false);
  r.rows.release_one(0, kA);
  r.rows.release_one(1, kB);  // B joins at frame 1: frame 0 is not its
  r.take(kA, 0);
  r.rows.heard(kB, at_ms(0), true);
  r.take(kB, 1);
  r.rows.done(kB);  // drained after frame 1
  const auto rows = a_presents_frames_1_and_2(r);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_TRUE(rows[0].late_nodes.empty());
  EXPECT_TRUE(rows[1].late_nodes.empty());
  EXPECT_EQ(rows[2].late_nodes, std::vector<NodeId>{kB});
}

TEST(FrameRowsTest, WithSwaplockOffANodeThatLeftIsLateInTheWaitingRowsOfItsFrames) {
  Rows r(false);
  r.rows.release_one(0, kA);
  r.rows.release_one(0, kB);
  r.rows.release_one(1, kB);
  r.take(kB, 0);
  r.rows.left(kB);  // crashed in frame 1
  r.take(kA, 0);
  const auto rows = a_presents_frames_1_and_2(r);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_TRUE(rows[0].late_nodes.empty());
  EXPECT_EQ(rows[1].late_nodes, std::vector<NodeId>{kB});
  EXPECT_TRUE(rows[2].late_nodes.empty());  // frame 2 was not yet anyone's when it left
}

TEST(FrameRowsTest, WithSwaplockOffANodeThatTalksButSendsNoReadyIsNotWaitedForPastTheStallWait) {
  Rows r(false);
  r.rows.release_one(0, kA);
  r.rows.release_one(0, kB);
  r.rows.given_frame(kB, at_ms(0));
  r.take(kA, 0);
  for (std::int64_t ms = 250; ms <= 2000; ms += 250) r.rows.heard(kB, at_ms(ms), false);  // clock sync only
  EXPECT_EQ(r.rows.quiet_at(kB), at_ms(2000));
  EXPECT_EQ(r.rows.silent_at(kB), at_ms(3000));
  EXPECT_TRUE(r.emit(at_ms(1999)).empty());
  EXPECT_EQ(r.emit(at_ms(2000)).size(), 1u);
  r.rows.heard(kB, at_ms(2100), true);  // a Ready: waited for again
  EXPECT_EQ(r.rows.quiet_at(kB), at_ms(3100));
}

}  // namespace
}  // namespace wallsync::sync
