#include "roadlux/protocol/transport.hpp"

#include <fmt/format.h>

#include "roadlux/protocol/codec.hpp"

namespace roadlux::protocol {

std::string bind_and_resolve(zmq::socket_t& socket, const std::string& endpoint) {
  socket.bind(endpoint);
  return socket.get(zmq::sockopt::last_endpoint);
}

StatePublisher::StatePublisher(zmq::context_t& ctx, const std::string& endpoint, bool bind,
                               const std::optional<CurveClientKeys>& curve)
    : socket_(ctx, zmq::socket_type::xpub) {
  if (curve) make_curve_client(socket_, curve->client, curve->server_public_key);
  socket_.set(zmq::sockopt::linger, 2000);  // ms: let queued states leave before close
  socket_.set(zmq::sockopt::sndhwm, 10000);
  if (bind) {
    endpoint_ = bind_and_resolve(socket_, endpoint);
  } else {
    socket_.connect(endpoint);
    endpoint_ = endpoint;
  }
}

void StatePublisher::drain_subscriptions() {
  zmq::message_t msg;
  while (socket_.recv(msg, zmq::recv_flags::dontwait)) {
    // XPUB delivers subscriptions as a message whose first byte is 1 (subscribe) or 0.
    if (msg.size() >= 1) subscribers_ += (static_cast<const unsigned char*>(msg.data())[0] == 1) ? 1 : -1;
  }
}

bool StatePublisher::wait_for_subscriber(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  drain_subscriptions();
  while (subscribers_ <= 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, left);
    drain_subscriptions();
  }
  return true;
}

void StatePublisher::publish(const v1::Envelope& envelope) { publish_bytes(encode(envelope)); }

void StatePublisher::publish_bytes(std::string_view bytes) {
  drain_subscriptions();
  socket_.send(zmq::buffer(bytes.data(), bytes.size()), zmq::send_flags::none);
}

ControlClient::ControlClient(zmq::context_t& ctx, std::string endpoint, std::optional<CurveClientKeys> curve)
    : ctx_(ctx), endpoint_(std::move(endpoint)), curve_(std::move(curve)), socket_(ctx, zmq::socket_type::req) {
  reconnect();
}

void ControlClient::reconnect() {
  socket_ = zmq::socket_t(ctx_, zmq::socket_type::req);
  socket_.set(zmq::sockopt::linger, 0);
  if (curve_) make_curve_client(socket_, curve_->client, curve_->server_public_key);
  socket_.connect(endpoint_);
}

Result<std::string> ControlClient::call_bytes(std::string_view bytes, std::chrono::milliseconds timeout) {
  socket_.send(zmq::buffer(bytes.data(), bytes.size()), zmq::send_flags::none);
  zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
  zmq::poll(&item, 1, timeout);
  zmq::message_t reply;
  if (!(item.revents & ZMQ_POLLIN) || !socket_.recv(reply, zmq::recv_flags::dontwait)) {
    reconnect();
    return make_error(fmt::format("no reply from {} within {} ms (is `roadlux serve` running there{}?)", endpoint_, timeout.count(),
                                  curve_ ? ", with --curve-key and this client's public key in its --curve-clients folder"
                                         : ", without --curve-key"));
  }
  return std::string(static_cast<const char*>(reply.data()), reply.size());
}

Result<v1::ControlReply> ControlClient::call(const v1::ControlRequest& request, std::chrono::milliseconds timeout) {
  v1::Envelope env = make_envelope(++seq_);
  *env.mutable_request() = request;
  auto raw = call_bytes(encode(env), timeout);
  if (!raw) return raw.error();
  auto d = decode(raw->data(), raw->size(), kTransportMaxMessageBytes);
  if (!d) return make_error("bad reply from server: " + d.message());
  if (d->body_case() != v1::Envelope::kReply) return make_error("server answered with something other than a reply");
  return d->reply();
}

}  // namespace roadlux::protocol
