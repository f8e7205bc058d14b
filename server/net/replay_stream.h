#pragma once
// A recording played to one viewer connection: the poses of its poses.bvh,
// read a frame at a time and paced by a timer at the recording's rate times
// the speed, with pause and seek. Runs on the connection's io_context thread.

#include <memory>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "common/bvh/bvh_frame_reader.h"
#include "proto/framed_socket.h"

namespace posewatch {

class ReplayStream : public std::enable_shared_from_this<ReplayStream> {
 public:
  ReplayStream(asio::io_context& io, std::shared_ptr<FramedSocket> socket, int64_t recording,
               BvhFrameReader frames, double metres_per_unit);
  // Applies a request (start, speed, paused) and reports the state.
  void Control(const wire::ReplayRequest& request);
  void Stop();

 private:
  void Schedule();
  void SendStatus(const std::string& error = {});
  double rate() const { return 1.0 / frames_.frame_time(); }
  double duration() const { return frames_.frame_count() * frames_.frame_time(); }

  asio::steady_timer timer_;
  std::shared_ptr<FramedSocket> socket_;
  int64_t recording_;
  BvhFrameReader frames_;
  double metres_per_unit_;
  std::vector<double> values_;  // the frame read, then as transforms
  std::vector<glm::dquat> rotations_;
  std::vector<glm::dvec3> translations_;
  int frame_ = 0;  // the next to send
  double speed_ = 1;
  bool paused_ = true;
  uint64_t sequence_ = 0;
};

}  // namespace posewatch
