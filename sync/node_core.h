// NodeCore: a render node's frame state machine, sans-IO.
//
// It owns the node's clock sync (to master time), its display (a RetraceClock
// on the node's local timeline, from the node's config: refresh, display
// drift, phase) and the genlock servo that steers that display onto the
// master's house sync, and it produces the node's NodeFrameRecords. The caller
// (the Asio node process in node/, or sim::Simulator) feeds it events with the
// node's local time and carries out the returned NodeOutput:
//   send       the messages, in order (the transport sends Hello itself, from
//              hello(), and answers Challenge with Auth itself: HMAC is not here);
//   render     start drawing that frame into the back buffer now; call
//              on_rendered() when done;
//   present    wait until `submit_local` (absolute deadline), hand the swap
//              to the display (it flips on the first retrace at or after the
//              hand-over, as a vsynced SwapBuffers does), wait for the flip
//              (`at_local`, or whole `period`s later after a late
//              hand-over), then call on_presented();
//   wake_at    call on_wake() no later than this local time (early is harmless);
//   quit       the master ended the connection (Quit or Refuse): exit with it.
// At most one render and one present are outstanding; the core never asks to
// render a frame before the previous one is presented and its recorded flip
// has come (the back buffer is busy until the swap; a display moved under an
// outstanding swap can flip later than the caller waited): until then it
// asks for a wake-up at the flip.
//
// Frame flow: FrameStart f (queued if f-1 is not yet presented) → render →
// Ready f with every record not yet sent → Swap f → present on the local
// retrace for Swap.target_retrace → record. With genlock on, that retrace is
// the local retrace nearest clock_sync.to_local(house time of the target);
// with genlock off, the first one at or after it. With swaplock off the core
// presents on the first retrace after rendering without waiting for Swap.
// A FrameStart marked drain (the run's end) is answered, once the frame
// before it is presented, with a Ready carrying the last records at once:
// nothing is rendered or presented for it. One that comes while a frame is
// being rendered is answered at once, and that frame is never shown (the
// master stopped waiting for it: a stop, or a node stuck at the end).
// The swap is handed over as early as it can be without flipping a retrace
// early: a guard (kHandOverGuard plus what the genlock slew can move the
// display in two periods) after the retrace before the target, or at once
// when the Swap comes later than that. The display flips on the first retrace
// at or after the hand-over, and that is what the record says, even where a
// genlock phase step moved the display under an outstanding swap. A node process woken late, or starved by
// a busy machine, still makes the target while it hands over before the
// target retrace itself; a later hand-over slips to the next retrace at or
// after it (missed_retraces counts the slip).
// Side flow: TimeRequest every clock_sync_interval_ms, at least every
// kMaxRequestGap (the answers are how the node notices a hung master); after each TimeResponse
// the genlock servo measures the phase of the local retrace nearest now against
// the house sync and steps or slews the display; a GenlockReport goes out about
// once a second and at once when the servo first reports LOCKED (the master
// admits the node to the barrier on it).
// Record times: t_present_true_ns and t_swap_received_true_ns use
// NodeOptions::local_to_true when given (the node's known simulated clock),
// else the clock-sync estimate of master time.
// Thread safety: none; one owner. Deterministic.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config/config.h"
#include "sync/frame_record.h"
#include "sync/house_sync.h"
#include "sync/protocol.h"
#include "sync/time.h"

namespace wallsync::sync {

class RetraceClock;
class ClockSync;

struct NodeOptions {
  std::function<TimePoint(TimePoint t_local)> local_to_true;  // optional
  Duration report_interval = std::chrono::seconds(1);
};

struct RenderRequest {
  FrameNumber frame;
  std::int64_t scene_time_ns = 0;
  std::array<double, 3> head_offset_m{};
};

struct PresentRequest {
  FrameNumber frame;
  std::int64_t local_retrace = 0;  // index on the node's RetraceClock
  TimePoint at_local{};            // that retrace's local time: the flip
  TimePoint submit_local{};        // hand the swap over at this local time
  Duration period{};               // the display's refresh period (a late hand-over
                                   // flips a whole number of periods after at_local)
};

struct NodeOutput {
  std::vector<Message> send;
  std::optional<RenderRequest> render;
  std::optional<PresentRequest> present;
  std::optional<TimePoint> wake_at;  // local time
  std::optional<std::string> quit;   // reason
  bool quit_failed = false;          // the master said this node's run failed
};

enum class NodePhase {
  kConnecting,  // Hello sent, no Welcome yet
  kSyncing,     // joined; clock sync / genlock converging
  kRunning,     // reported ready; takes part in frames when the master sends them
  kQuit,
};

class NodeCore {
 public:
  static constexpr Duration kHandOverGuard = std::chrono::microseconds(200);
  static constexpr Duration kMaxRequestGap = std::chrono::milliseconds(250);

  // Requires: self indexes config.nodes.
  NodeCore(const config::Config& config, config::NodeId self, NodeOptions options = {});
  ~NodeCore();
  NodeCore(NodeCore&&) noexcept;
  NodeCore& operator=(NodeCore&&) noexcept;

  // The first message of a connection.
  msg::Hello hello() const;
  // Welcome, Refuse, FrameStart, Swap, TimeResponse, Quit; others are ignored.
  NodeOutput on_message(const Message& message, TimePoint now_local);
  NodeOutput on_wake(TimePoint now_local);
  // Requires: frame is the one of the last RenderRequest. ms_gpu: GPU time, 0 for
  // none. ms_render: the renderer's own time for the frame; without it, the time
  // from the RenderRequest to now.
  NodeOutput on_rendered(FrameNumber frame, TimePoint now_local, double ms_gpu,
                         std::optional<double> ms_render = std::nullopt);
  // Requires: frame is the one of the last PresentRequest. submitted_local: when
  // the caller actually handed the swap over (its lateness against submit_local
  // is recorded as the wake-up error); now_local: now, after the flip (the next
  // frame may start rendering), default submitted_local.
  NodeOutput on_presented(FrameNumber frame, TimePoint submitted_local,
                          std::optional<TimePoint> now_local = std::nullopt);

  // The records not yet sent, the last kMaxRecordsPerQuit of them, for the
  // Quit of a node that stops on its own; none are sent after this.
  std::vector<NodeFrameRecord> take_unsent();

  NodePhase phase() const;
  config::NodeId id() const;
  const std::string& name() const;
  // The servo state as GenlockReport carries it: 0 unlocked, 1 locking, 2 locked.
  std::uint8_t genlock_state() const;
  const RetraceClock& display() const;
  const ClockSync& clock_sync() const;
  const HouseSync& house() const;  // valid after Welcome
  std::int64_t frames_presented() const;
  // Local display retrace time nearest t_local (for tests and the simulator).
  TimePoint nearest_retrace(TimePoint t_local) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wallsync::sync
