#pragma once
// What the relay delivers for one session (on the library's threads), held
// until the session's io thread takes it. Bounded: when the io thread falls
// behind, messages are dropped, not memory spent: poses first, then
// statuses (each supersedes the last), and only then the oldest.

#include <algorithm>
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
    if (capacity_ > 0 && waiting_.size() >= capacity_) {
      if (r.message.has_pose()) {
        ++dropped_poses_;
        return false;
      }
      auto drop = FirstOf([](const Relayed& m) { return m.message.has_pose(); });
      if (drop == waiting_.end())
        drop = FirstOf([](const Relayed& m) { return m.message.has_status(); });
      if (drop == waiting_.end()) drop = waiting_.begin();
      ++(drop->message.has_pose() ? dropped_poses_ : dropped_others_);
      waiting_.erase(drop);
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
  // Dropped so far: poses, and the rest.
  uint64_t dropped_poses() const {
    std::lock_guard lock(mutex_);
    return dropped_poses_;
  }
  uint64_t dropped_others() const {
    std::lock_guard lock(mutex_);
    return dropped_others_;
  }

 private:
  template <class Pred>
  std::deque<Relayed>::iterator FirstOf(Pred pred) {
    return std::find_if(waiting_.begin(), waiting_.end(), pred);
  }

  const size_t capacity_;
  mutable std::mutex mutex_;
  std::deque<Relayed> waiting_;
  bool told_ = false;
  uint64_t dropped_poses_ = 0, dropped_others_ = 0;
};

}  // namespace posewatch
