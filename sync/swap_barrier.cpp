#include "sync/swap_barrier.h"

#include <cstdio>
#include <cstdlib>

namespace wallsync::sync {
namespace {

void require(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: SwapBarrier: %s\n", what);
    std::abort();
  }
}

}  // namespace

SwapBarrier::SwapBarrier(config::LatePolicy policy, Duration timeout)
    : policy_(policy), timeout_(timeout) {
  require(timeout > Duration::zero(), "timeout must be positive");
}

void SwapBarrier::ensure(config::NodeId node) {
  if (node.value >= slots_.size()) {
    slots_.resize(node.value + 1, Slot::kNone);
    arrived_.resize(node.value + 1, false);
  }
}

void SwapBarrier::admit(config::NodeId node) {
  ensure(node);
  if (slots_[node.value] == Slot::kNone) slots_[node.value] = Slot::kPendingAdmit;
}

BarrierStep SwapBarrier::remove(config::NodeId node, TimePoint now) {
  if (node.value >= slots_.size() || slots_[node.value] == Slot::kNone) return {};
  const bool was_member = slots_[node.value] == Slot::kMember;
  slots_[node.value] = Slot::kNone;
  if (!was_member) return {};
  --members_;
  if (arrived_[node.value]) {
    arrived_[node.value] = false;
    --arrived_count_;
  }
  if (!open_) return {};
  return maybe_release(now);
}

void SwapBarrier::open(FrameNumber frame, TimePoint now) {
  require(!open_, "open() while a frame is open");
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    if (slots_[i] == Slot::kPendingAdmit) {
      slots_[i] = Slot::kMember;
      ++members_;
    }
    arrived_[i] = false;
  }
  arrived_count_ = 0;
  open_ = true;
  late_reported_ = false;
  frame_ = frame;
  opened_at_ = now;
  last_arrival_.reset();
  opened_with_ = static_cast<std::uint32_t>(members_);
}

BarrierStep SwapBarrier::arrive(config::NodeId node, FrameNumber frame, TimePoint now) {
  if (!open_ || frame != frame_ || !is_member(node) || arrived_[node.value]) return {};
  arrived_[node.value] = true;
  ++arrived_count_;
  last_arrival_ = now;
  BarrierStep step = maybe_release(now);
  step.by_ready = step.kind == BarrierStep::Kind::kReleased;
  return step;
}

BarrierStep SwapBarrier::poll(TimePoint now) {
  const auto due = deadline();
  if (!due || now < *due) return {};
  std::vector<config::NodeId> late;
  for (std::size_t i = 0; i < slots_.size(); ++i)
    if (slots_[i] == Slot::kMember && !arrived_[i]) late.push_back(config::NodeId{static_cast<std::uint32_t>(i)});
  switch (policy_) {
    case config::LatePolicy::kDrop:
      for (const auto n : late) {
        slots_[n.value] = Slot::kNone;
        --members_;
      }
      return release(now, true, std::move(late));
    case config::LatePolicy::kWait: {
      late_reported_ = true;
      BarrierStep step;
      step.kind = BarrierStep::Kind::kLate;
      step.frame = frame_;
      step.late = std::move(late);
      step.timed_out = true;
      step.nodes_in_barrier = opened_with_;
      return step;
    }
    case config::LatePolicy::kStop: {
      open_ = false;
      BarrierStep step;
      step.kind = BarrierStep::Kind::kStopped;
      step.frame = frame_;
      step.late = std::move(late);
      step.timed_out = true;
      step.last_arrival = last_arrival_;
      step.nodes_in_barrier = opened_with_;
      return step;
    }
  }
  return {};
}

BarrierStep SwapBarrier::maybe_release(TimePoint now) {
  if (arrived_count_ < members_) return {};
  return release(now, false, {});
}

BarrierStep SwapBarrier::release(TimePoint now, bool timed_out, std::vector<config::NodeId> late) {
  (void)now;
  BarrierStep step;
  step.kind = BarrierStep::Kind::kReleased;
  step.frame = frame_;
  for (std::size_t i = 0; i < slots_.size(); ++i)
    if (slots_[i] == Slot::kMember && arrived_[i]) step.arrived.push_back(config::NodeId{static_cast<std::uint32_t>(i)});
  step.late = std::move(late);
  step.last_arrival = last_arrival_;
  step.timed_out = timed_out;
  step.nodes_in_barrier = opened_with_;
  open_ = false;
  return step;
}

std::optional<TimePoint> SwapBarrier::deadline() const {
  if (!open_ || late_reported_) return std::nullopt;
  return opened_at_ + timeout_;
}

bool SwapBarrier::is_member(config::NodeId node) const {
  return node.value < slots_.size() && slots_[node.value] == Slot::kMember;
}

bool SwapBarrier::has_arrived(config::NodeId node) const {
  return open_ && is_member(node) && arrived_[node.value];
}

std::vector<config::NodeId> SwapBarrier::members() const {
  std::vector<config::NodeId> out;
  for (std::size_t i = 0; i < slots_.size(); ++i)
    if (slots_[i] == Slot::kMember) out.push_back(config::NodeId{static_cast<std::uint32_t>(i)});
  return out;
}

std::size_t SwapBarrier::member_count() const { return members_; }

BarrierTree::BarrierTree(std::size_t count, std::size_t fanout) : count_(count), fanout_(fanout) {
  require(fanout >= 2, "tree fan-out must be at least 2");
}

std::optional<std::size_t> BarrierTree::parent(std::size_t index) const {
  if (index == 0) return std::nullopt;
  return (index - 1) / fanout_;
}

std::vector<std::size_t> BarrierTree::children(std::size_t index) const {
  std::vector<std::size_t> out;
  for (std::size_t k = 1; k <= fanout_; ++k) {
    const std::size_t c = index * fanout_ + k;
    if (c >= count_) break;
    out.push_back(c);
  }
  return out;
}

std::size_t BarrierTree::subtree_size(std::size_t index) const {
  if (index >= count_) return 0;
  // Level by level: the subtree's vertices at each depth form one contiguous range.
  std::size_t total = 0;
  std::size_t lo = index;
  std::size_t hi = index;  // inclusive
  while (lo < count_) {
    total += (hi < count_ ? hi : count_ - 1) - lo + 1;
    lo = lo * fanout_ + 1;
    hi = hi * fanout_ + fanout_;
  }
  return total;
}

std::size_t BarrierTree::depth(std::size_t index) const {
  std::size_t d = 1;
  while (index > 0) {
    index = (index - 1) / fanout_;
    ++d;
  }
  return d;
}

std::size_t BarrierTree::height() const { return count_ == 0 ? 0 : depth(count_ - 1); }

}  // namespace wallsync::sync
