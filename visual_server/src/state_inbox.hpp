#pragma once
// The state stream's receiving end: drains the SUB socket each frame, decodes and validates
// every message, keeps the newest valid state (latest state wins) and counts the rest. A
// rejected message leaves the last good state in place.
//
// Seq policy (protocol v1.1): a state's seq must be at least 1 and greater than that of every
// state accepted before; anything else is rejected as stale, so two publishers or a replay
// that jumps back cannot put an older pose on screen. reset_sequence() forgets the history.

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

#include <zmq.hpp>

#include "roadlux/protocol/validate.hpp"
#include "roadlux/v1/envelope.pb.h"

namespace roadlux::visual_server {

class StateInbox {
 public:
  // seq is the envelope's (0 when the message did not decode).
  using OnReject = std::function<void(const std::string& why, uint64_t seq)>;
  // `vctx` (the loaded lamp set's unit ids, ...) is the server's and outlives the inbox.
  StateInbox(zmq::socket_t& socket, size_t max_message_bytes, const protocol::ValidationContext& vctx, OnReject on_reject);

  // Reads the waiting messages without blocking (at most kMaxPerDrain, so a flood cannot hold
  // the frame); true when a new state was taken. Retries an interrupted receive (EINTR).
  bool drain();
  static constexpr int kMaxPerDrain = 10000;
  static constexpr std::chrono::milliseconds kMaxDrainTime{25};  // the rest waits for the next turn

  const v1::FrameState& state() const { return state_; }
  uint64_t seq() const { return seq_; }
  // control's set_state goes through here too, so the newest state has one owner. It takes
  // the next seq (newest accepted + 1) and returns it.
  uint64_t set(v1::FrameState state);
  void reset_sequence() { newest_accepted_ = 0; }
  // The renderer took the current state: a later state no longer supersedes an unseen one.
  void mark_rendered() { unrendered_ = false; }
  // Called with the bytes of every state taken from the stream, as received (the server's tap).
  void set_on_accept(std::function<void(const void* data, size_t size)> f) { on_accept_ = std::move(f); }

  uint64_t received() const { return received_; }
  // Valid states replaced by a newer one before any frame was rendered from them.
  uint64_t superseded() const { return superseded_; }

 private:
  void take(v1::FrameState state, uint64_t seq);
  zmq::socket_t& socket_;
  size_t max_bytes_;
  const protocol::ValidationContext& vctx_;
  OnReject on_reject_;
  std::function<void(const void*, size_t)> on_accept_;
  v1::FrameState state_;
  uint64_t seq_ = 0, newest_accepted_ = 0, received_ = 0, superseded_ = 0;
  bool unrendered_ = false;
};

}  // namespace roadlux::visual_server
