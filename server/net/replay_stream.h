#pragma once
// A recording played to one viewer connection: the poses of its poses.bvh,
// paced by a timer at the recording's rate times the speed, with pause and
// seek. Runs on the connection's io_context thread.

#include <memory>

#include "common/motion/pose_track.h"
#include "proto/framed_socket.h"

namespace posewatch {

class ReplayStream : public std::enable_shared_from_this<ReplayStream> {
 public:
  ReplayStream(asio::io_context& io, std::shared_ptr<FramedSocket> socket, int64_t recording,
               PoseTrack track, double metres_per_unit);
  // Applies a request (start, speed, paused) and reports the state.
  void Control(const wire::ReplayRequest& request);
  void Stop();

 private:
  void Schedule();
  void SendStatus();
  double duration() const { return track_.frame_count / track_.frame_rate; }

  asio::steady_timer timer_;
  std::shared_ptr<FramedSocket> socket_;
  int64_t recording_;
  PoseTrack track_;
  double metres_per_unit_;
  int frame_ = 0;  // the next to send
  double speed_ = 1;
  bool paused_ = true;
  uint64_t sequence_ = 0;
};

}  // namespace posewatch
