#include "state_inbox.hpp"

#include <cerrno>
#include <chrono>

#include <fmt/format.h>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"

namespace roadlux::visual_server {

namespace pr = roadlux::protocol;

StateInbox::StateInbox(zmq::socket_t& socket, size_t max_message_bytes, const pr::ValidationContext& vctx,
                       OnReject on_reject)
    : socket_(socket), max_bytes_(max_message_bytes), vctx_(vctx), on_reject_(std::move(on_reject)) {
  pr::set_pose({0, 0, 0}, {}, state_.mutable_ego_pose());  // until the first state arrives
}

void StateInbox::take(v1::FrameState state, uint64_t seq) {
  if (unrendered_) ++superseded_;
  unrendered_ = true;
  state_ = std::move(state);
  seq_ = newest_accepted_ = seq;
}

uint64_t StateInbox::set(v1::FrameState state) {
  take(std::move(state), newest_accepted_ + 1);
  return seq_;
}

bool StateInbox::drain() {
  bool took = false;
  zmq::message_t msg;
  const auto start = std::chrono::steady_clock::now();
  for (int n = 0; n < kMaxPerDrain; ++n) {
    // A time budget too: 1000 queued 1 MiB messages at 20 ms each would hold the frame 20 s.
    if (n > 0 && std::chrono::steady_clock::now() - start > kMaxDrainTime) return took;
    zmq::recv_result_t got;
    try {
      got = socket_.recv(msg, zmq::recv_flags::dontwait);
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;  // a signal arrived: try again
      on_reject_(fmt::format("state socket: {}", e.what()), 0);
      return took;
    }
    if (!got) return took;
    ++received_;
    auto d = pr::decode(msg.data(), msg.size(), max_bytes_);
    if (!d) {
      on_reject_(d.message(), 0);
      continue;
    }
    if (d->body_case() != v1::Envelope::kState) {
      on_reject_("the state stream carries FrameState envelopes only", d->seq());
      continue;
    }
    if (d->seq() == 0) {
      on_reject_("seq 0: a state's seq must be at least 1 (0 means \"no state\" in stats.last_seq)", 0);
      continue;
    }
    if (d->seq() <= newest_accepted_) {
      on_reject_(fmt::format("seq {}: stale, not greater than the newest accepted seq {} (seq must increase; a restarted "
                             "sender sends reset_sequence first)", d->seq(), newest_accepted_), d->seq());
      continue;
    }
    auto problems = pr::validate_envelope(*d, vctx_);
    if (!problems.empty()) {
      on_reject_(fmt::format("seq {}: {}", d->seq(), pr::format_problems(problems)), d->seq());
      continue;
    }
    took = true;
    take(std::move(*d->mutable_state()), d->seq());
    if (on_accept_) on_accept_(msg.data(), msg.size());
  }
  return took;
}

}  // namespace roadlux::visual_server
