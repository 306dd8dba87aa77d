#pragma once
// ZeroMQ transport: the state stream (XPUB -> SUB) and the control channel (REQ -> ROUTER),
// either in the clear (loopback) or under CURVE (curve.hpp).

#include <chrono>
#include <optional>
#include <string>
#include <string_view>

#include <zmq.hpp>

#include "roadlux/protocol/curve.hpp"
#include "roadlux/support/error.hpp"
#include "roadlux/v1/envelope.pb.h"

namespace roadlux::protocol {

// Binds `socket` to `endpoint` (tcp://127.0.0.1:* picks a free port) and returns the endpoint
// actually bound, so that a caller can print or publish it.
std::string bind_and_resolve(zmq::socket_t& socket, const std::string& endpoint);

// Publishes states. Uses XPUB so that it can see the subscription arrive and thereby avoid
// ZeroMQ's slow-joiner effect: a message published before the subscriber's subscription has
// reached the publisher is silently dropped by PUB.
class StatePublisher {
 public:
  StatePublisher(zmq::context_t& ctx, const std::string& endpoint, bool bind = false,
                 const std::optional<CurveClientKeys>& curve = std::nullopt);
  // Blocks until at least one subscriber has subscribed, or the timeout passes (false).
  bool wait_for_subscriber(std::chrono::milliseconds timeout);
  void publish(const v1::Envelope& envelope);
  void publish_bytes(std::string_view bytes);  // any bytes, for tests of the receiver
  const std::string& endpoint() const { return endpoint_; }

 private:
  void drain_subscriptions();
  zmq::socket_t socket_;
  std::string endpoint_;
  int subscribers_ = 0;
};

// A request/reply client with a timeout. After a timeout the REQ socket is rebuilt, since a
// REQ socket that sent without receiving cannot send again.
class ControlClient {
 public:
  ControlClient(zmq::context_t& ctx, std::string endpoint, std::optional<CurveClientKeys> curve = std::nullopt);
  // Sends the request in an envelope; returns the reply, or why there is none.
  Result<v1::ControlReply> call(const v1::ControlRequest& request, std::chrono::milliseconds timeout);
  // Sends raw bytes and returns the raw reply (for tests of bad input).
  Result<std::string> call_bytes(std::string_view bytes, std::chrono::milliseconds timeout);

 private:
  void reconnect();
  zmq::context_t& ctx_;
  std::string endpoint_;
  std::optional<CurveClientKeys> curve_;
  zmq::socket_t socket_;
  uint64_t seq_ = 0;
};

}  // namespace roadlux::protocol
