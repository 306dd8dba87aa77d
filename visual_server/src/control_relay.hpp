#pragma once
// The control socket's own thread. It owns the ROUTER socket (and its disconnect monitor),
// answers ping, stats and shutdown itself, at once, however long a frame takes; everything
// else (set_state, capture, load_scene, upload_photometry, ...) goes to the render thread over
// an inproc pair, whose replies it sends back to their client. So a request never waits behind
// a frame unless it needs the renderer, and a client's replies keep their order only per
// request kind (the answer to a fast request may overtake a slower one's).

#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <zmq.hpp>

#include "roadlux/protocol/curve.hpp"
#include "roadlux/v1/envelope.pb.h"

namespace roadlux::visual_server {

// Who sent a control request: its ROUTER routing id, whether it framed the request with an
// empty delimiter (REQ does, DEALER may not), and the file descriptor of its connection, so
// that a wait can be dropped when that connection closes (-1 for inproc).
struct Peer {
  std::string id;
  bool delimiter = false;
  int fd = -1;
};

class ControlRelay {
 public:
  // Binds `endpoint` (throws zmq::error_t when it cannot). max_bytes is ZMQ_MAXMSGSIZE.
  ControlRelay(zmq::context_t& ctx, const std::string& endpoint, size_t max_bytes, const std::optional<protocol::CurveKeyPair>& curve);
  ~ControlRelay();  // stops and joins the thread
  ControlRelay(const ControlRelay&) = delete;
  ControlRelay& operator=(const ControlRelay&) = delete;

  const std::string& endpoint() const { return endpoint_; }
  // The thread begins; `ping_text` is the pong's message.
  void start(std::string ping_text);

  // --- the render thread's side ---
  zmq::socket_t& render_socket() { return render_; }  // to poll for POLLIN
  enum class Event { kNone, kRequest, kDisconnect };
  // The next forwarded request (peer, envelope bytes) or closed connection (*fd), never blocking.
  Event next(Peer* peer, zmq::message_t* payload, int* fd);
  void reply(const Peer& peer, const std::string& envelope_bytes);
  // What stats answers from now on (the render thread's counters after its latest turn).
  void publish_stats(const v1::ControlReply& stats);
  bool shutdown_requested() const { return shutdown_; }

 private:
  void run();
  bool receive(Peer* peer, zmq::message_t* payload);
  bool answer_fast(const Peer& peer, const zmq::message_t& payload);
  void send_to(const Peer& peer, const std::string& bytes);
  void drain_monitor();
  void drain_replies();

  zmq::socket_t router_, monitor_, relay_, render_;
  std::string endpoint_, ping_text_;
  size_t max_bytes_;
  std::mutex stats_mu_;
  v1::ControlReply stats_;
  uint64_t stats_seq_ = 0;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::atomic<bool> stop_{false}, shutdown_{false};
  std::thread thread_;
};

}  // namespace roadlux::visual_server
