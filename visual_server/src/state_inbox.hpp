#pragma once
// The state stream's receiving end: drains the SUB socket each frame, decodes and validates
// every message, keeps the newest valid state (latest state wins) and counts the rest. A
// rejected message leaves the last good state in place.

#include <cstdint>
#include <functional>
#include <string>

#include <zmq.hpp>

#include "roadlux/protocol/validate.hpp"
#include "roadlux/v1/envelope.pb.h"

namespace roadlux::visual_server {

class StateInbox {
 public:
  using OnReject = std::function<void(const std::string& why)>;
  StateInbox(zmq::socket_t& socket, size_t max_message_bytes, OnReject on_reject);

  // Reads every waiting message without blocking; true when a new state was taken. Retries
  // an interrupted receive (EINTR) instead of failing.
  bool drain();

  const v1::FrameState& state() const { return state_; }
  uint64_t seq() const { return seq_; }
  // control's set_state goes through here too, so the newest state has one owner.
  void set(v1::FrameState state, uint64_t seq);

  uint64_t received() const { return received_; }
  uint64_t superseded() const { return superseded_; }

 private:
  zmq::socket_t& socket_;
  size_t max_bytes_;
  OnReject on_reject_;
  protocol::ValidationContext vctx_;
  v1::FrameState state_;
  uint64_t seq_ = 0, received_ = 0, superseded_ = 0;
};

}  // namespace roadlux::visual_server
