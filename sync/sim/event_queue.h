// The simulator's event queue and the storage of messages in flight.
//
// Events are ordered by (time, sequence number): two events at one time run
// in the order they were pushed, so a run never depends on heap internals.
// Messages and Ready batches (tree topology) in flight live in slabs and
// events refer to them by slot, which keeps events small and cheap to move.
// Thread safety: none; owned by one Simulator.
#pragma once

#include <cstdint>
#include <functional>
#include <queue>
#include <utility>
#include <vector>

#include "sync/protocol.h"

namespace wallsync::sync::sim {

enum class Kind : std::uint8_t {
  kToMaster,      // a message (or a batch in tree mode) reaches the master's interface
  kMasterTake,    // the master takes the next message from its interface
  kDisconnect,    // the master notices a dead connection
  kToNode,        // a message reaches a node
  kTreeSwap,      // a Swap reaches a tree vertex (relayed onward)
  kTreeReady,     // a batch of Readys reaches a tree vertex
  kRelayTimeout,  // a tree vertex stops waiting for its subtree
  kNodeWake,
  kNodeRendered,
  kNodePresent,
  kNodeConnect,
  kMasterWake,
  kFault,
  kFlush,
};

struct Ev {
  std::int64_t t = 0;  // true time, ns
  std::uint64_t seq = 0;
  Kind kind = Kind::kFlush;
  std::uint32_t node = 0;
  std::uint32_t gen = 0;   // the node process incarnation it belongs to
  std::int64_t a = 0;      // frame, fault index, batch flag ...
  std::uint32_t slot = 0;  // message or batch slot
  bool operator>(const Ev& o) const { return t != o.t ? t > o.t : seq > o.seq; }
};

// Ready messages travelling together through a tree vertex: (node, message slot).
using Batch = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

class EventQueue {
 public:
  void push(Ev e) {
    e.seq = seq_++;
    heap_.push(e);
  }
  bool empty() const { return heap_.empty(); }
  const Ev& top() const { return heap_.top(); }
  void pop() { heap_.pop(); }

  std::uint32_t store(Message m) { return put(messages_, free_messages_, std::move(m)); }
  const Message& peek(std::uint32_t slot) const { return messages_[slot]; }
  Message take(std::uint32_t slot) {
    free_messages_.push_back(slot);
    return std::move(messages_[slot]);
  }
  void discard(std::uint32_t slot) { free_messages_.push_back(slot); }

  std::uint32_t store_batch(Batch b) { return put(batches_, free_batches_, std::move(b)); }
  Batch take_batch(std::uint32_t slot) {
    free_batches_.push_back(slot);
    return std::move(batches_[slot]);
  }

 private:
  template <typename T>
  static std::uint32_t put(std::vector<T>& slab, std::vector<std::uint32_t>& free, T value) {
    if (!free.empty()) {
      const std::uint32_t s = free.back();
      free.pop_back();
      slab[s] = std::move(value);
      return s;
    }
    slab.push_back(std::move(value));
    return static_cast<std::uint32_t>(slab.size() - 1);
  }

  std::priority_queue<Ev, std::vector<Ev>, std::greater<Ev>> heap_;
  std::uint64_t seq_ = 0;
  std::vector<Message> messages_;
  std::vector<std::uint32_t> free_messages_;
  std::vector<Batch> batches_;
  std::vector<std::uint32_t> free_batches_;
};

}  // namespace wallsync::sync::sim
