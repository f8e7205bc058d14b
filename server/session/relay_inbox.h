#pragma once
// What the relay delivers for one session (on the library's threads), held
// until the session's io thread takes it. Bounded: when the io thread falls
// behind, poses are dropped, not memory spent, and alerts and statuses keep
// their place.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>

#include "server/session/session_relay.h"

namespace posewatch {

class RelayInbox {
 public:
  explicit RelayInbox(size_t capacity) : capacity_(capacity) {}

  // Adds R (any thread); true when the io thread must be told to Take
  // (it was not already).
  bool Push(Relayed r) {
    std::lock_guard lock(mutex_);
    if (waiting_.size() >= capacity_) {
      ++dropped_;
      if (r.message.has_pose()) return false;
      auto pose = waiting_.begin();
      while (pose != waiting_.end() && !pose->message.has_pose()) ++pose;
      waiting_.erase(pose != waiting_.end() ? pose : waiting_.begin());
    }
    waiting_.push_back(std::move(r));
    return !std::exchange(told_, true);
  }
  // Everything waiting, in order (io thread).
  std::deque<Relayed> Take() {
    std::lock_guard lock(mutex_);
    told_ = false;
    return std::exchange(waiting_, {});
  }
  uint64_t dropped() const {
    std::lock_guard lock(mutex_);
    return dropped_;
  }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::deque<Relayed> waiting_;
  bool told_ = false;
  uint64_t dropped_ = 0;
};

}  // namespace posewatch
