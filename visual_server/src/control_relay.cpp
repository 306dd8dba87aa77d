#include "control_relay.hpp"

#include <cerrno>
#include <cstring>
#include <vector>

#include <fmt/format.h>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/protocol/validate.hpp"

namespace roadlux::visual_server {

namespace pr = roadlux::protocol;

namespace {

constexpr int kMaxRequestsPerTurn = 64;
constexpr size_t kMaxFastRequestBytes = 256;

// Frames between the two threads: a kind byte, then its parts.
constexpr char kRequest = 'R', kDisconnect = 'D';

template <class F>
auto retry_eintr(F&& f) {
  for (;;) {
    try {
      return f();
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
    }
  }
}

void send_parts(zmq::socket_t& s, std::initializer_list<zmq::const_buffer> parts) {
  size_t i = 0;
  for (const auto& p : parts) {
    const bool last = ++i == parts.size();
    retry_eintr([&] { return s.send(p, last ? zmq::send_flags::none : zmq::send_flags::sndmore); });
  }
}

}  // namespace

ControlRelay::ControlRelay(zmq::context_t& ctx, const std::string& endpoint, size_t max_bytes,
                           const std::optional<pr::CurveKeyPair>& curve)
    : router_(ctx, zmq::socket_type::router),
      monitor_(ctx, zmq::socket_type::pair),
      relay_(ctx, zmq::socket_type::pair),
      render_(ctx, zmq::socket_type::pair),
      max_bytes_(max_bytes) {
  router_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(max_bytes));
  router_.set(zmq::sockopt::router_mandatory, true);
  router_.set(zmq::sockopt::sndhwm, 64);
  router_.set(zmq::sockopt::linger, 1000);  // ms: a reply queued just before close (shutdown's) still leaves
  if (curve) pr::make_curve_server(router_, *curve);
  const std::string tag = fmt::format("{}", static_cast<const void*>(this));
  if (zmq_socket_monitor(router_.handle(), ("inproc://roadlux-control-monitor-" + tag).c_str(), ZMQ_EVENT_DISCONNECTED) != 0)
    throw zmq::error_t();
  monitor_.set(zmq::sockopt::linger, 0);
  monitor_.connect("inproc://roadlux-control-monitor-" + tag);
  for (zmq::socket_t* s : {&relay_, &render_}) {
    s->set(zmq::sockopt::linger, 0);
    s->set(zmq::sockopt::sndhwm, 0);  // no limit: the other end is this process, and drains
    s->set(zmq::sockopt::rcvhwm, 0);
  }
  render_.bind("inproc://roadlux-control-relay-" + tag);
  relay_.connect("inproc://roadlux-control-relay-" + tag);
  endpoint_ = pr::bind_and_resolve(router_, endpoint);
}

ControlRelay::~ControlRelay() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  zmq_socket_monitor(router_.handle(), nullptr, 0);
}

void ControlRelay::start(std::string ping_text) {
  ping_text_ = std::move(ping_text);
  thread_ = std::thread([this] { run(); });
}

void ControlRelay::publish_stats(const v1::ControlReply& stats) {
  std::lock_guard lock(stats_mu_);
  stats_ = stats;
  stats_seq_ = stats.stats().last_seq();
}

void ControlRelay::run() {
  while (!stop_) {
    zmq::pollitem_t items[] = {{router_.handle(), 0, ZMQ_POLLIN, 0},
                               {monitor_.handle(), 0, ZMQ_POLLIN, 0},
                               {relay_.handle(), 0, ZMQ_POLLIN, 0}};
    try {
      zmq::poll(items, 3, std::chrono::milliseconds(50));
      drain_replies();
      drain_monitor();
      Peer peer;
      zmq::message_t payload;
      for (int n = 0; n < kMaxRequestsPerTurn && receive(&peer, &payload); ++n) {
        if (answer_fast(peer, payload)) continue;
        const char kind = kRequest;
        const char delimiter = peer.delimiter ? 1 : 0;
        const int32_t fd = peer.fd;
        send_parts(relay_, {zmq::buffer(&kind, 1), zmq::buffer(peer.id), zmq::buffer(&delimiter, 1), zmq::buffer(&fd, 4),
                            zmq::buffer(payload.data(), payload.size())});
      }
    } catch (const zmq::error_t& e) {
      if (e.num() == ETERM) return;
      // Anything else: the next turn tries again; a request lost here times out at its client.
    }
  }
}

// ping, stats and shutdown: answered here, now. False for anything else (including what does
// not decode: the render thread answers that, and counts it).
bool ControlRelay::answer_fast(const Peer& peer, const zmq::message_t& payload) {
  // ping, stats and shutdown envelopes are a few bytes: anything larger (an upload of 16 MiB)
  // goes on undecoded, so that it is parsed once, by the render thread.
  if (payload.size() > kMaxFastRequestBytes) return false;
  auto d = pr::decode(payload.data(), payload.size(), max_bytes_);
  if (!d || d->body_case() != v1::Envelope::kRequest) return false;
  const auto kind = d->request().request_case();
  if (kind != v1::ControlRequest::kPing && kind != v1::ControlRequest::kStats && kind != v1::ControlRequest::kShutdown) return false;
  if (!pr::validate_envelope(*d, pr::ValidationContext{}).empty()) return false;
  v1::Envelope env;
  {
    std::lock_guard lock(stats_mu_);
    env = pr::make_envelope(stats_seq_);
    if (kind == v1::ControlRequest::kStats) {
      *env.mutable_reply() = stats_;
      env.mutable_reply()->mutable_stats()->set_uptime_s(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
    }
  }
  if (kind == v1::ControlRequest::kPing) {
    env.mutable_reply()->set_ok(true);
    env.mutable_reply()->set_message(ping_text_);
  } else if (kind == v1::ControlRequest::kShutdown) {
    env.mutable_reply()->set_ok(true);
    env.mutable_reply()->set_message("shutting down");
    shutdown_ = true;  // after the reply is queued below; the render loop ends at its next turn
  }
  send_to(peer, pr::encode(env));
  return true;
}

// Never blocks: a reply to a client that has gone (EHOSTUNREACH under ROUTER_MANDATORY) or
// that reads nothing (its queue full, EAGAIN) is dropped.
void ControlRelay::send_to(const Peer& peer, const std::string& bytes) {
  try {
    retry_eintr([&] { return router_.send(zmq::buffer(peer.id), zmq::send_flags::sndmore | zmq::send_flags::dontwait); });
    if (peer.delimiter) retry_eintr([&] { return router_.send(zmq::const_buffer{}, zmq::send_flags::sndmore); });
    retry_eintr([&] { return router_.send(zmq::buffer(bytes), zmq::send_flags::none); });
  } catch (const zmq::error_t& e) {
    if (e.num() != EHOSTUNREACH && e.num() != EAGAIN) throw;
  }
}

// One request off the ROUTER socket: [routing id][empty delimiter][envelope] from REQ, or
// without the delimiter from DEALER. False when none is waiting.
bool ControlRelay::receive(Peer* peer, zmq::message_t* payload) {
  zmq::message_t id;
  if (!retry_eintr([&] { return router_.recv(id, zmq::recv_flags::dontwait); })) return false;
  peer->id = id.to_string();
  peer->fd = -1;
  std::vector<zmq::message_t> parts;
  for (bool more = id.more(); more;) {
    zmq::message_t m;
    (void)retry_eintr([&] { return router_.recv(m, zmq::recv_flags::none); });
    more = m.more();
    // The frames read off the wire carry their connection's descriptor (the routing id, made
    // by ROUTER, does not); -1 for inproc.
    if (peer->fd < 0) peer->fd = zmq_msg_get(m.handle(), ZMQ_SRCFD);
    if (parts.size() < 3) parts.push_back(std::move(m));  // anything beyond is malformed anyway
  }
  peer->delimiter = !parts.empty() && parts[0].size() == 0;
  const size_t body = peer->delimiter ? 1 : 0;
  *payload = parts.size() == body + 1 ? std::move(parts[body]) : zmq::message_t();
  return true;
}

// A connection closed (the monitor's ZMQ_EVENT_DISCONNECTED): the render thread drops its waits.
void ControlRelay::drain_monitor() {
  for (;;) {
    zmq::message_t event, address;
    if (!retry_eintr([&] { return monitor_.recv(event, zmq::recv_flags::dontwait); })) return;
    if (event.more()) (void)retry_eintr([&] { return monitor_.recv(address, zmq::recv_flags::none); });
    if (event.size() < 6) continue;
    uint16_t id = 0;
    int32_t fd = -1;
    std::memcpy(&id, event.data(), 2);
    std::memcpy(&fd, static_cast<const char*>(event.data()) + 2, 4);
    if (id != ZMQ_EVENT_DISCONNECTED || fd < 0) continue;
    const char kind = kDisconnect;
    send_parts(relay_, {zmq::buffer(&kind, 1), zmq::buffer(&fd, 4)});
  }
}

// The render thread's replies: [routing id][delimiter flag][envelope bytes].
void ControlRelay::drain_replies() {
  for (;;) {
    zmq::message_t id;
    if (!retry_eintr([&] { return relay_.recv(id, zmq::recv_flags::dontwait); })) return;
    zmq::message_t flag, bytes;
    (void)retry_eintr([&] { return relay_.recv(flag, zmq::recv_flags::none); });
    (void)retry_eintr([&] { return relay_.recv(bytes, zmq::recv_flags::none); });
    Peer peer;
    peer.id = id.to_string();
    peer.delimiter = flag.size() == 1 && *static_cast<const char*>(flag.data()) == 1;
    send_to(peer, bytes.to_string());
  }
}

ControlRelay::Event ControlRelay::next(Peer* peer, zmq::message_t* payload, int* fd) {
  zmq::message_t kind;
  if (!retry_eintr([&] { return render_.recv(kind, zmq::recv_flags::dontwait); })) return Event::kNone;
  std::vector<zmq::message_t> parts;
  for (bool more = kind.more(); more;) {
    zmq::message_t m;
    (void)retry_eintr([&] { return render_.recv(m, zmq::recv_flags::none); });
    more = m.more();
    parts.push_back(std::move(m));
  }
  const char k = kind.size() == 1 ? *static_cast<const char*>(kind.data()) : 0;
  if (k == kDisconnect && parts.size() == 1 && parts[0].size() == 4) {
    std::memcpy(fd, parts[0].data(), 4);
    return Event::kDisconnect;
  }
  if (k != kRequest || parts.size() != 4 || parts[1].size() != 1 || parts[2].size() != 4) return Event::kNone;
  peer->id = parts[0].to_string();
  peer->delimiter = *static_cast<const char*>(parts[1].data()) == 1;
  std::memcpy(&peer->fd, parts[2].data(), 4);
  *payload = std::move(parts[3]);
  return Event::kRequest;
}

void ControlRelay::reply(const Peer& peer, const std::string& envelope_bytes) {
  const char delimiter = peer.delimiter ? 1 : 0;
  send_parts(render_, {zmq::buffer(peer.id), zmq::buffer(&delimiter, 1), zmq::buffer(envelope_bytes)});
}

}  // namespace roadlux::visual_server
