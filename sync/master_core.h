// MasterCore: the master's frame state machine, sans-IO.
//
// It owns the membership, the swap barrier, frame numbering, swap-target
// scheduling and the turning of node statistics into report records. The
// caller (the Asio master in master/, or sim::Simulator) feeds it events with
// the master's time `now` and carries out the returned MasterOutput: send each
// message, close the listed connections, write the records, and call
// on_tick() again no later than `wake_at`. Calling on_tick early is harmless.
//
// The frame (DESIGN.md): FrameStart f goes to every barrier member; each
// answers Ready f (carrying its records of f-1); when the barrier releases,
// Swap{f, target, release} goes to the arrived nodes and FrameStart f+1 right
// after it. target = the first house retrace at or after
// release + max one-way latency estimate over the members + swap_margin_us.
// The one-way estimate of a node is the second largest of its last 8
// TimeRequest delays seen through its reported offset (t2 − (t1 + offset
// estimate)), the largest while it has fewer than 3, clamped to
// [kMinLatency, kMaxLatency]; kDefaultLatency until it reports.
// With swaplock off there is no barrier: each node gets FrameStart f+1 as soon
// as its Ready f arrives and presents without a Swap; the run records the
// event "swaplock_off" and cluster records show what the nodes did.
//
// Join: the transport checks Hello with check_hello() (answer Refuse with the
// error's message on failure), runs the challenge-response itself, and then
// calls on_joined(), which answers Welcome. The node syncs its clock (and
// genlock); the GenlockReport in which it says LOCKED (or any report when
// genlock is off) admits it to the barrier at the next frame boundary
// (event "rejoined" for a node that was in the wall before). Frames start once
// every configured node is admitted (but those whose launched process exited
// meanwhile, on_process_gone), or start_timeout after the first join with the
// nodes admitted so far.
// Disconnect: removed from the barrier at once (event "dropped" from the
// wall, "left" otherwise; status "disconnected"). Barrier timeout: the late policy (events "late",
// "dropped", "stopped"). A dropped node that is still connected and sends a
// late Ready gets that frame's Swap (it presents late) and is admitted again at
// the next frame boundary.
// End: after frame_limit frames, or once the next frame would be shown
// run_duration or more after the first (swaplock off, or with no node in the
// wall: a period short of run_duration by the clock), one
// more FrameStart, marked drain, brings the last records (the node answers
// it at once without rendering; its Ready gets Quit, not Swap); stop()
// drains the same way from the open frame (its FrameStart went out
// unmarked; a member still rendering it, or a dropped node still rendering
// a late frame, is drained in it), at most
// kStopDrainWait; finish() ends at once. A node outside the wall at the
// drain that owes a record (dropped, or back from a late Swap: it gets the
// drain's FrameStart) is waited for up to kDroppedRecordWait, so every
// presented frame's record arrives. With swaplock off the end waits for a
// node not yet drained only while it is heard from (kSilentRecordWait) and
// sends Readys (that, or the barrier timeout if longer); one that talks but
// is stuck in its frame, and every node at a stop(), is drained in its frame
// (a drain FrameStart for the frame after it; kStopDrainWait to answer).
// Nodes not waited for get the event "late". The last MasterOutput has finished = true.
// Records (sync/frame_rows.h): only one per frame released to the node
// counts (event "bad_record" for the first other); a frame's cluster record
// waits for every node it was released to, a dropped one up to
// kDroppedRecordWait and, with swaplock off, a silent or stalled one up to
// its quiet time (sync/frame_rows.h), one drained in its frame until it
// answers; cluster records come out in frame order.
// Status: "ok" once in the wall; at the end "absent" (never connected) or
// "joining" (never in the wall).
// Thread safety: none; one owner. Deterministic: no clocks, no randomness, no
// unordered iteration.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "config/config.h"
#include "config/result.h"
#include "sync/frame_record.h"
#include "sync/house_sync.h"
#include "sync/protocol.h"
#include "sync/time.h"

namespace wallsync::sync {

struct MasterOptions {
  TimePoint run_start{};                        // master time of run time 0 and house retrace 0
  std::optional<std::int64_t> frame_limit;      // frames to present (>= 1)
  std::optional<Duration> run_duration;         // or: run time after the first frame
  Duration start_timeout = std::chrono::seconds(10);
  // Maps a node's local time to true time (its known simulated clock). When
  // set, timing records state the real clock-offset and genlock errors; when
  // empty they are NaN.
  std::function<TimePoint(config::NodeId, TimePoint t_local)> local_to_true;
};

enum class MasterNodeState {
  kAbsent,    // not connected
  kJoining,   // connected, Welcome sent, not yet in the barrier
  kAdmitted,  // enters the barrier at the next frame boundary
  kActive,    // in the wall: gets FrameStart, counted in the barrier
  kDropped,   // connected but removed by the late policy
};

struct Outgoing {
  config::NodeId to;
  Message message;
};

struct MasterOutput {
  std::vector<Outgoing> send;             // in order
  std::vector<config::NodeId> disconnect; // close after sending (Refuse/Quit already queued)
  std::vector<NodeFrameRecord> frames;    // frames.csv rows, arrival order
  std::vector<ClusterFrameRecord> cluster;// cluster.csv rows, frame order
  std::vector<TimingRecord> timing;       // timing.csv rows
  std::vector<Event> events;
  std::vector<std::pair<config::NodeId, std::string>> status;  // summary status changes
  std::optional<TimePoint> wake_at;       // master time; empty: only events wake it
  bool finished = false;                  // the run is over; nothing more will be sent
};

class MasterCore {
 public:
  static constexpr Duration kDefaultLatency = std::chrono::milliseconds(1);
  static constexpr Duration kMinLatency = std::chrono::microseconds(20);
  static constexpr Duration kMaxLatency = std::chrono::milliseconds(20);
  // How long a frame's cluster record waits for the record of a node the late
  // policy dropped but that is still connected (a slow node often presented
  // that frame late: without its record a split would not show). At most the
  // reports' flush interval, so a stopped node delays cluster.csv by 1 s.
  static constexpr Duration kDroppedRecordWait = std::chrono::seconds(1);
  // Swaplock off (no barrier, no late policy): how long a cluster record
  // waits for a node that owes its record but has sent nothing at all (nodes
  // send a clock-sync request at least every 250 ms), so a hung node does not
  // hold cluster.csv. A node that talks but sends no Ready (a hung renderer)
  // is waited for this long or the barrier timeout, whichever is longer; at
  // the end it is then drained in its frame (kStopDrainWait more to answer).
  static constexpr Duration kSilentRecordWait = std::chrono::seconds(1);
  // How long stop() waits for the open frame's Ready (a stalled node under the
  // wait policy must not hold a Ctrl-C), and, with swaplock off, how long a
  // node drained in its frame has to answer.
  static constexpr Duration kStopDrainWait = std::chrono::milliseconds(500);

  MasterCore(const config::Config& config, MasterOptions options);
  ~MasterCore();
  MasterCore(MasterCore&&) noexcept;
  MasterCore& operator=(MasterCore&&) noexcept;

  // Cluster, version, node name, tiles and "already connected" checks.
  // Error code kRefused; the message is the Refuse reason.
  Result<config::NodeId> check_hello(const msg::Hello& hello) const;
  // The same checks except "already connected": whether a Hello may replace a
  // connection of its node that the transport found silent (the config alone decides).
  static Result<config::NodeId> check_hello_ignoring_connected(const config::Config& config,
                                                               const msg::Hello& hello);
  // Requires: check_hello() accepted this node and it is kAbsent.
  MasterOutput on_joined(config::NodeId node, TimePoint now);
  // Ready, TimeRequest, GenlockReport, Quit; anything else from a node is
  // ignored. A Ready out of order (a frame the node was not given, or one it
  // answered) or a record with another retrace than its present time's is
  // malformed: the node gets a failed Quit saying why and is disconnected.
  MasterOutput on_message(config::NodeId from, const Message& message, TimePoint now);
  // `why`: the detail of its dropped/left event.
  MasterOutput on_disconnected(config::NodeId node, TimePoint now,
                               const std::string& why = "disconnected");
  // The launcher saw the node's process exit: frames need not wait for it to
  // start (once every other node is admitted); it may still join later.
  MasterOutput on_process_gone(config::NodeId node, TimePoint now);
  MasterOutput on_tick(TimePoint now);
  // Ends the run now: Quit to every connected node, pending records out.
  MasterOutput finish(TimePoint now, const std::string& reason);
  // An orderly stop (a signal): ends the run at the open frame's Ready (a
  // member still rendering it, with swaplock off every node, is drained in
  // its frame: its answer counts as that Ready), so the records of every
  // presented frame arrive, or at kStopDrainWait; Quit carries `reason`.
  // finish() when frames have not started or when called again.
  MasterOutput stop(TimePoint now, const std::string& reason);

  const HouseSync& house() const;
  MasterNodeState node_state(config::NodeId node) const;
  bool started() const;
  bool finished() const;
  std::int64_t frames_released() const;  // Swaps sent, counted per frame
  FrameNumber open_frame() const;        // the frame being collected
  std::size_t node_count() const;
  // The node's current one-way latency estimate used for swap targets.
  Duration latency_estimate(config::NodeId node) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wallsync::sync
