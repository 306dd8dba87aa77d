#include "state_inbox.hpp"

#include <cerrno>

#include <fmt/format.h>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"

namespace roadlux::visual_server {

namespace pr = roadlux::protocol;

StateInbox::StateInbox(zmq::socket_t& socket, size_t max_message_bytes, OnReject on_reject)
    : socket_(socket), max_bytes_(max_message_bytes), on_reject_(std::move(on_reject)) {
  pr::set_pose({0, 0, 0}, {}, state_.mutable_ego_pose());  // until the first state arrives
}

void StateInbox::set(v1::FrameState state, uint64_t seq) {
  state_ = std::move(state);
  seq_ = seq;
}

bool StateInbox::drain() {
  bool took = false;
  zmq::message_t msg;
  for (;;) {
    zmq::recv_result_t got;
    try {
      got = socket_.recv(msg, zmq::recv_flags::dontwait);
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;  // a signal arrived: try again
      on_reject_(fmt::format("state socket: {}", e.what()));
      return took;
    }
    if (!got) return took;
    ++received_;
    auto d = pr::decode(msg.data(), msg.size(), max_bytes_);
    if (!d) {
      on_reject_(d.message());
      continue;
    }
    if (d->body_case() != v1::Envelope::kState) {
      on_reject_("the state stream carries FrameState envelopes only");
      continue;
    }
    auto problems = pr::validate_envelope(*d, vctx_);
    if (!problems.empty()) {
      on_reject_(fmt::format("seq {}: {}", d->seq(), pr::format_problems(problems)));
      continue;
    }
    if (took) ++superseded_;
    took = true;
    seq_ = d->seq();
    state_ = std::move(*d->mutable_state());
  }
}

}  // namespace roadlux::visual_server
