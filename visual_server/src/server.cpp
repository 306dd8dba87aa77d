#include "roadlux/visual_server/server.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <numeric>
#include <optional>

#include <fmt/format.h>
#include <zmq.hpp>

#include "roadlux/headlamps/photometry_io.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/curve.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/protocol/validate.hpp"
#include "frame_capture.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "roadlux/visual_server/gl_context.hpp"
#include "roadlux/visual_server/renderer.hpp"
#include "control_relay.hpp"
#include "state_inbox.hpp"

namespace roadlux::visual_server {

using Clock = std::chrono::steady_clock;
namespace pr = roadlux::protocol;

namespace {

// At most one line a second; counts what it held back.
class RateLimitedLog {
 public:
  void log(const std::string& line, bool quiet) {
    const auto now = Clock::now();
    if (now - last_ < std::chrono::seconds(1)) {
      ++suppressed_;
      return;
    }
    if (!quiet) {
      if (suppressed_) fmt::print(stderr, "roadlux serve: ({} similar lines suppressed)\n", suppressed_);
      fmt::print(stderr, "roadlux serve: {}\n", line);
    }
    suppressed_ = 0;
    last_ = now;
  }

 private:
  Clock::time_point last_{};
  uint64_t suppressed_ = 0;
};

// Bounds of the control channel (docs/protocol.md).
constexpr size_t kMaxRejectionsKept = 32;   // stats.rejected
constexpr size_t kMaxReasonBytes = 1024;     // one rejection reason, in stats and logs
constexpr size_t kMaxCapturesWaiting = 16;   // captures waiting for their frame at once
constexpr double kMaxCaptureWaitS = 60.0;    // however long a capture asks to wait
constexpr int kMaxRequestsPerTurn = 32;      // requests for the renderer handled between two frames

// At most kMaxReasonBytes, cut on a UTF-8 character boundary (proto3 strings must be UTF-8).
std::string capped(std::string s) {
  if (s.size() <= kMaxReasonBytes) return s;
  size_t n = kMaxReasonBytes - 16;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;
  s.resize(n);
  s += " ... (truncated)";
  return s;
}

struct PendingCapture {
  Peer peer;
  uint64_t request_seq = 0;
  uint64_t min_seq = 0;
  v1::ImageFormat format = v1::IMAGE_FORMAT_PNG;
  Clock::time_point deadline;
  double wait_s = 0;  // what the deadline stands for, s (the request's timeout, capped)
};

}  // namespace

struct Server::Impl {
  ServerConfig cfg;
  zmq::context_t zmq_ctx;
  std::unique_ptr<pr::ZapHandler> zap;  // before the sockets: it must outlive their handshakes
  std::unique_ptr<zmq::socket_t> sub, tap;
  uint64_t tap_dropped = 0;
  std::unique_ptr<ControlRelay> control;  // the control socket's thread
  std::unique_ptr<GlContext> gl;
  std::unique_ptr<Renderer> renderer;
  std::unique_ptr<StateInbox> inbox;
  VehicleLamps lamps;
  pr::ValidationContext vctx;
  RateLimitedLog stream_log, control_log;
  std::string asset_root;  // cfg.asset_root, or the scene file's folder; empty: none

  // The frame rendered from the newest good state.
  bool state_dirty = true;
  uint64_t rendered_seq = 0;
  uint64_t frames = 0;
  double last_render_ms = 0;
  std::deque<double> frame_ms;

  uint64_t rejected = 0;
  std::deque<v1::Rejection> rejections;  // the newest kMaxRejectionsKept
  std::string last_state_error, last_control_error, last_error;
  std::string scene_name;
  Clock::time_point started = Clock::now();
  std::vector<PendingCapture> pending;  // at most kMaxCapturesWaiting
  uint64_t captures_dropped = 0;
  SunPosition last_sun{};
  std::string last_sun_source = "none (no frame yet)";
  std::map<std::string, VehicleLamps> alt_lamps;  // the scene's lamps.ego_sets, by tag
  std::string last_lamp_set;                      // of the newest frame
  bool shutdown = false;
  Clock::time_point stats_published{};

  void reject(const std::string& why_in, bool on_stream, uint64_t seq) {
    ++rejected;
    std::string why = capped(why_in);
    (on_stream ? stream_log : control_log).log(fmt::format("rejected {}: {}", on_stream ? "state" : "request", why), cfg.quiet);
    v1::Rejection r;
    r.set_seq(seq);
    r.set_channel(on_stream ? "state" : "control");
    r.set_reason(why);
    r.set_uptime_s(std::chrono::duration<double>(Clock::now() - started).count());
    rejections.push_back(std::move(r));
    if (rejections.size() > kMaxRejectionsKept) rejections.pop_front();
    (on_stream ? last_state_error : last_control_error) = why;
    last_error = std::move(why);
  }

  v1::ControlReply stats_reply() const {
    v1::ControlReply r;
    r.set_ok(true);
    auto* s = r.mutable_stats();
    s->set_frames_rendered(frames);
    s->set_last_seq(rendered_seq);
    s->set_messages_received(inbox->received());
    s->set_messages_rejected(rejected);
    s->set_states_superseded(inbox->superseded());
    s->set_uptime_s(std::chrono::duration<double>(Clock::now() - started).count());
    s->set_mean_frame_ms(frame_ms.empty() ? 0.0 : std::accumulate(frame_ms.begin(), frame_ms.end(), 0.0) / frame_ms.size());
    s->set_width(static_cast<uint32_t>(cfg.width));
    s->set_height(static_cast<uint32_t>(cfg.height));
    s->set_last_error(last_error);
    s->set_last_state_error(last_state_error);
    s->set_last_control_error(last_control_error);
    for (const v1::Rejection& j : rejections) *s->add_rejected() = j;
    s->set_captures_waiting(static_cast<uint32_t>(pending.size()));
    s->set_captures_dropped(captures_dropped);
    s->set_tap_dropped(tap_dropped);
    s->set_protocol_minor(pr::kProtocolMinor);
    s->set_renderer(gl ? gl->description() : "");
    s->set_scene(scene_name);
    for (const PassTiming& p : renderer->pass_timings()) {
      v1::PassStats ps;
      ps.set_gpu_ms(p.gpu_ms);
      ps.set_frames(p.frames);
      (*s->mutable_passes())[p.name] = ps;
    }
    for (const std::string& n : variant_names(renderer->last_variant())) s->add_variant(n);
    s->set_pass_timer(renderer->timer_method());
    s->set_sun_azimuth_rad(last_sun.azimuth_rad);
    s->set_sun_elevation_rad(last_sun.elevation_rad);
    s->set_sun_source(last_sun_source);
    s->set_ego_lamp_set(last_lamp_set);
    for (const auto& [tag, l] : alt_lamps) s->add_ego_lamp_sets(tag);
    for (const std::string& m : renderer->materials_uploaded()) s->add_materials_uploaded(m);
    for (const ProgramTiming& p : renderer->program_timings()) {
      auto* ps = s->add_programs();
      ps->set_name(p.name);
      for (const std::string& n : variant_names(p.variant)) ps->add_variant(n);
      ps->set_compile_ms(p.compile_ms);
    }
    return r;
  }

  // Never blocks: a recorder that cannot keep up loses messages (counted), the loop does not wait.
  void tap_publish(const void* data, size_t size) {
    if (!tap) return;
    try {
      if (!tap->send(zmq::const_buffer(data, size), zmq::send_flags::dontwait)) ++tap_dropped;
    } catch (const zmq::error_t&) {
      ++tap_dropped;
    }
  }

  void send_reply(const Peer& peer, const v1::ControlReply& reply) {
    v1::Envelope env = pr::make_envelope(rendered_seq);
    *env.mutable_reply() = reply;
    control->reply(peer, pr::encode(env));
  }

  void send_error(const Peer& peer, const std::string& why, uint64_t seq) {
    reject(why, false, seq);
    v1::ControlReply r;
    r.set_ok(false);
    r.set_error(capped(why));
    send_reply(peer, r);
  }

  void reply_capture(const PendingCapture& pc) {
    v1::ControlReply r;
    r.set_ok(true);
    auto* c = r.mutable_capture();
    c->set_seq(rendered_seq);
    c->set_frame_index(frames);
    c->set_width(static_cast<uint32_t>(cfg.width));
    c->set_height(static_cast<uint32_t>(cfg.height));
    c->set_format(pc.format);
    c->set_render_ms(last_render_ms);
    auto bytes = encode_frame(*renderer, pc.format);
    if (!bytes) {
      send_error(pc.peer, "capture failed: " + bytes.message(), pc.request_seq);
      return;
    }
    c->set_image(std::move(*bytes));
    c->set_frame_json(renderer->glare_report_json());
    send_reply(pc.peer, r);
  }

  // Answers the waiting captures whose frame exists, and those whose time is up.
  void serve_captures() {
    const auto now = Clock::now();
    std::erase_if(pending, [&](const PendingCapture& pc) {
      if (frames > 0 && rendered_seq >= pc.min_seq) {
        reply_capture(pc);
        return true;
      }
      if (now >= pc.deadline) {
        send_error(pc.peer,
                   fmt::format("capture: no frame from seq >= {} within {:.3g} s{} (newest state seq {}, rendered {})", pc.min_seq,
                               pc.wait_s, pc.wait_s >= kMaxCaptureWaitS ? " (the server's longest wait)" : "", inbox->seq(),
                               rendered_seq),
                   pc.request_seq);
        return true;
      }
      return false;
    });
  }

  std::string ping_text() const {
    return fmt::format("pong: roadlux {} protocol v{}.{}, {}x{}, {}{}", ROADLUX_VERSION, pr::kProtocolVersion, pr::kProtocolMinor,
                       cfg.width, cfg.height, gl->description(), zap ? ", CURVE" : "");
  }

  std::optional<std::string> resolve_asset(const std::string& path, std::string* why) const {
    namespace fs = std::filesystem;
    if (asset_root.empty()) {
      *why = fmt::format("{}: this server has no asset root; start it with --assets DIR (or --scene FILE, whose folder "
                         "becomes the root)", path);
      return std::nullopt;
    }
    const fs::path p(path);
    if (p.is_absolute()) {
      *why = fmt::format("{}: absolute paths are not accepted; give a path inside the asset root {}", path, asset_root);
      return std::nullopt;
    }
    std::error_code ec;
    const fs::path root = fs::weakly_canonical(fs::absolute(asset_root), ec);
    const fs::path full = fs::weakly_canonical(root / p, ec);
    const auto rel = full.lexically_relative(root);
    if (rel.empty() || *rel.begin() == "..") {
      *why = fmt::format("{}: resolves outside the asset root {}", path, root.string());
      return std::nullopt;
    }
    // A FIFO or a device would block the render loop in open() or read().
    if (fs::exists(full, ec) && !fs::is_regular_file(full, ec)) {
      *why = fmt::format("{}: not a regular file (a FIFO, device or folder is refused)", path);
      return std::nullopt;
    }
    return full.string();
  }

  void handle_request(const Peer& peer, const zmq::message_t& msg) {
    const size_t limit = cfg.max_control_bytes ? cfg.max_control_bytes : pr::kMaxControlMessageBytes;
    auto d = pr::decode(msg.data(), msg.size(), limit);
    if (!d) return send_error(peer, d.message(), 0);
    const uint64_t seq = d->seq();
    if (d->body_case() != v1::Envelope::kRequest)
      return send_error(peer, "the control socket takes ControlRequest envelopes only", seq);
    auto problems = pr::validate_envelope(*d, vctx);
    if (!problems.empty()) return send_error(peer, pr::format_problems(problems), seq);
    const v1::ControlRequest& req = d->request();
    v1::ControlReply ok;
    ok.set_ok(true);
    switch (req.request_case()) {
      case v1::ControlRequest::kPing:
        ok.set_message(ping_text());  // the control thread answers pings; this one came through anyway
        return send_reply(peer, ok);
      case v1::ControlRequest::kStats:
        return send_reply(peer, stats_reply());
      case v1::ControlRequest::kSetState: {
        const uint64_t taken = inbox->set(req.set_state().state());
        state_dirty = true;
        tap_publish(msg.data(), msg.size());
        ok.set_message(fmt::format("state set (seq {})", taken));
        return send_reply(peer, ok);
      }
      case v1::ControlRequest::kResetSequence:
        inbox->reset_sequence();
        tap_publish(msg.data(), msg.size());
        ok.set_message("sequence reset: the next state may have any seq >= 1");
        return send_reply(peer, ok);
      case v1::ControlRequest::kCapture: {
        PendingCapture pc;
        pc.peer = peer;
        pc.request_seq = seq;
        pc.min_seq = req.capture().min_seq();
        pc.format = req.capture().format() == v1::IMAGE_FORMAT_UNSPECIFIED ? v1::IMAGE_FORMAT_PNG : req.capture().format();
        pc.wait_s = std::min(req.capture().timeout_s() > 0 ? req.capture().timeout_s() : 5.0, kMaxCaptureWaitS);
        pc.deadline = Clock::now() + std::chrono::microseconds(static_cast<int64_t>(pc.wait_s * 1e6));
        if (frames > 0 && rendered_seq >= pc.min_seq) return reply_capture(pc);
        if (pending.size() >= kMaxCapturesWaiting)
          return send_error(peer, fmt::format("capture: {} captures are waiting already (the most the server holds); "
                                              "try again once one is answered", pending.size()), seq);
        pending.push_back(std::move(pc));  // answered once a frame from seq >= min_seq exists, or at the deadline
        return;
      }
      case v1::ControlRequest::kLoadScene: {
        std::string why;
        auto full = resolve_asset(req.load_scene().path(), &why);
        if (!full) return send_error(peer, why, seq);
        auto scene = scenarios::load_scene_file(*full);
        if (!scene) return send_error(peer, scene.message(), seq);  // the current scene stays
        auto scene_lamps = VehicleLamps::for_scene(*scene);
        if (!scene_lamps)
          return send_error(peer, fmt::format("{}: lamps: {}", req.load_scene().path(), scene_lamps.message()), seq);
        auto alternatives = VehicleLamps::alternatives_for_scene(*scene);
        if (!alternatives)
          return send_error(peer, fmt::format("{}: lamps: {}", req.load_scene().path(), alternatives.message()), seq);
        if (auto set = renderer->set_scene(*scene); !set) return send_error(peer, set.message(), seq);
        use_lamps(std::move(*scene_lamps), std::move(*alternatives));
        scene_name = scene->name;
        state_dirty = true;
        tap_publish(msg.data(), msg.size());
        ok.set_message(fmt::format("scene {} loaded from {}", scene->name, req.load_scene().path()));
        return send_reply(peer, ok);
      }
      case v1::ControlRequest::kUploadPhotometry: {
        auto done = upload_photometry(req.upload_photometry());
        if (!done) return send_error(peer, "upload_photometry: " + done.message(), seq);
        tap_publish(msg.data(), msg.size());
        ok.set_message(*done);
        return send_reply(peer, ok);
      }
      case v1::ControlRequest::kShutdown:
        shutdown = true;
        ok.set_message("shutting down");
        return send_reply(peer, ok);
      case v1::ControlRequest::REQUEST_NOT_SET:
        break;
    }
    send_error(peer, "empty request", seq);
  }

  void use_lamps(VehicleLamps next, std::optional<std::map<std::string, VehicleLamps>> alternatives = std::nullopt) {
    lamps = std::move(next);
    renderer->set_lamps(lamps);
    vctx.known_lamp_ids = lamps.ego_units();
    if (alternatives) {
      alt_lamps = std::move(*alternatives);
      vctx.ego_lamp_sets.clear();
      for (const auto& [tag, l] : alt_lamps) vctx.ego_lamp_sets[tag] = l.ego_units();
    }
  }

  // The lamps a state asks for: one of the scene's alternative ego sets, or the scene's own
  // (validated: an unknown tag never gets here).
  const VehicleLamps& lamps_for(const v1::FrameState& st) const {
    if (st.ego_lamp_set().empty()) return lamps;
    auto it = alt_lamps.find(st.ego_lamp_set());
    return it == alt_lamps.end() ? lamps : it->second;
  }

  // Parsed in memory (never written anywhere); a TILT file is refused, since an upload has no
  // folder beside it.
  Result<std::string> upload_photometry(const v1::UploadPhotometry& up) {
    const std::string source = fmt::format("upload for unit {}", up.lamp_id());
    const std::string_view text(up.data());
    if (up.format() == v1::PHOTOMETRY_FORMAT_IES) {
      const size_t t = text.find("TILT=");
      if (t != std::string_view::npos) {
        const std::string_view value = text.substr(t + 5, 7);
        if (!value.starts_with("NONE") && !value.starts_with("INCLUDE"))
          return make_error(source + ": TILT=<file> cannot be uploaded; use TILT=INCLUDE or TILT=NONE");
      }
    }
    auto parsed = up.format() == v1::PHOTOMETRY_FORMAT_EULUMDAT ? headlamps::parse_eulumdat(text, source)
                                                                 : headlamps::parse_ies(text, source, "/nonexistent");
    if (!parsed) return parsed.error();
    std::optional<LampMounting> mounting;
    if (up.has_vehicle_from_lamp()) {
      const pr::YawPitchRoll ypr = pr::ypr_from_quat(pr::to_glm(up.vehicle_from_lamp().orientation()));
      if (std::abs(ypr.roll_rad) > 1e-6)
        return make_error(fmt::format("vehicle_from_lamp: a lamp's roll is not supported (got {:.4f} deg)", pr::rad_to_deg(ypr.roll_rad)));
      mounting = LampMounting{pr::to_glm(up.vehicle_from_lamp().position()), pr::rad_to_deg(ypr.yaw_rad),
                              pr::rad_to_deg(ypr.pitch_rad)};
    }
    VehicleLamps next = lamps;
    auto what = next.replace_photometry(up.lamp_id(), up.beam() == v1::BEAM_HIGH ? headlamps::BeamRole::kHigh : headlamps::BeamRole::kLow,
                                        std::make_shared<const headlamps::Photometry>(std::move(*parsed)), mounting, up.traffic());
    if (!what) return what.error();
    use_lamps(std::move(next));
    state_dirty = true;
    return *what;
  }

  // One turn of the loop: wait for input or the next frame, drain, answer, render.
  void step(Clock::duration period, Clock::time_point& next_frame, const std::atomic<bool>& stop);

  void render_frame() {
    const VehicleLamps& active = lamps_for(inbox->state());
    renderer->set_lamps(active);  // uploads only when the set (its version) changed
    last_lamp_set = inbox->state().ego_lamp_set();
    FrameInputs in = frame_inputs_from_state(inbox->state(), renderer->scene(), active, cfg.width, cfg.height);
    if (cfg.adaptation_cd_m2) in.exposure = exposure_for_adaptation(*cfg.adaptation_cd_m2);
    last_sun = in.sun;
    last_sun_source = in.sun_source;
    auto rendered = renderer->render(in, true);
    if (!rendered) {
      reject("render: " + rendered.message(), false, inbox->seq());  // the previous frame stays
      state_dirty = false;
      return;
    }
    const FrameTiming t = *rendered;
    if (gl->is_window()) {
      int fw = 0, fh = 0;
      gl->framebuffer_size(&fw, &fh);
      renderer->present(fw, fh);
      gl->swap_buffers();
    }
    ++frames;
    rendered_seq = inbox->seq();
    inbox->mark_rendered();
    state_dirty = false;
    last_render_ms = t.cpu_ms;
    frame_ms.push_back(t.cpu_ms);
    if (frame_ms.size() > 120) frame_ms.pop_front();
  }
};

Server::Server(ServerConfig config) : impl_(std::make_unique<Impl>()) { impl_->cfg = std::move(config); }
Server::~Server() = default;

Result<void> Server::run(const std::function<void(const Endpoints&)>& on_ready) {
  Impl& m = *impl_;
  const ServerConfig& cfg = m.cfg;
  scenarios::SceneDescription scene = cfg.scene ? *cfg.scene : scenarios::builtin_scene();
  if (!cfg.scene_path.empty()) {
    auto loaded = scenarios::load_scene_file(cfg.scene_path);
    if (!loaded) {
      return make_error(loaded.message());
    }
    scene = *loaded;
  }
  m.scene_name = scene.name;
  pr::silence_protobuf_log();
  auto gl = cfg.window ? create_window_context(cfg.width, cfg.height, "roadlux") : create_headless_context(cfg.width, cfg.height);
  if (!gl) return gl.error();
  m.gl = std::move(*gl);
  auto renderer = Renderer::create(cfg.width, cfg.height, scene);
  if (!renderer) {
    return make_error(renderer.message());
  }
  m.renderer = std::move(*renderer);
  m.renderer->set_lamp_cull_threshold(cfg.lamp_cull_cd_m2);
  auto scene_lamps = VehicleLamps::for_scene(scene);
  if (!scene_lamps) return make_error(fmt::format("{}: lamps: {}", scene.source, scene_lamps.message()));
  auto alternatives = VehicleLamps::alternatives_for_scene(scene);
  if (!alternatives) return make_error(fmt::format("{}: lamps: {}", scene.source, alternatives.message()));
  m.use_lamps(std::move(*scene_lamps), std::move(*alternatives));
  m.asset_root = !cfg.asset_root.empty() ? cfg.asset_root
                 : !cfg.scene_path.empty() ? std::filesystem::path(cfg.scene_path).parent_path().string()
                                           : std::string();
  if (m.asset_root.empty() && !cfg.scene_path.empty()) m.asset_root = ".";  // --scene file.json in the working directory
  std::optional<pr::CurveKeyPair> curve;
  if (cfg.curve_key_file.empty() != cfg.curve_clients_dir.empty())
    return make_error("CURVE needs both --curve-key SERVER.key and --curve-clients DIR");
  if (!cfg.curve_key_file.empty()) {
    auto keys = pr::read_curve_key_file(cfg.curve_key_file, true);
    if (!keys) return keys.error();
    auto clients = pr::read_curve_client_keys(cfg.curve_clients_dir);
    if (!clients) return clients.error();
    if (!cfg.quiet)
      fmt::print(stderr, "roadlux serve: CURVE on both sockets; {} client key(s) admitted from {}\n", clients->size(),
                 cfg.curve_clients_dir);
    curve = *keys;
    try {
      m.zap = std::make_unique<pr::ZapHandler>(m.zmq_ctx, std::move(*clients));
    } catch (const zmq::error_t& e) {
      return make_error(fmt::format("cannot start the CURVE authenticator: {}", e.what()));
    }
  } else {
    for (const std::string& ep : {cfg.state_endpoint, cfg.control_endpoint, cfg.tap_endpoint}) {
      if (ep.empty()) continue;
      if (!pr::is_local_endpoint(ep) && !cfg.allow_remote)
        return make_error(fmt::format("{}: not a loopback address; without CURVE anyone who reaches it could drive or stop "
                                      "the server. Give --curve-key SERVER.key --curve-clients DIR (see roadlux keygen), "
                                      "or --allow-remote to accept that", ep));
    }
    if (!cfg.quiet)
      fmt::print(stderr, "roadlux serve: no CURVE: {}\n", cfg.allow_remote ? "plain text, --allow-remote (anyone who reaches the endpoints is trusted)"
                                                                             : "accepting connections from this host only");
  }
  Endpoints ep;
  try {
    // ZMQ_MAXMSGSIZE at the application limit: ZeroMQ drops a larger message, and closes the
    // connection it came on, before buffering it.
    const size_t state_limit = cfg.max_state_bytes ? cfg.max_state_bytes : pr::kMaxStateMessageBytes;
    const size_t control_limit = cfg.max_control_bytes ? cfg.max_control_bytes : pr::kMaxControlMessageBytes;
    m.sub = std::make_unique<zmq::socket_t>(m.zmq_ctx, zmq::socket_type::sub);
    m.sub->set(zmq::sockopt::subscribe, "");
    m.sub->set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(state_limit));
    m.sub->set(zmq::sockopt::rcvhwm, 1000);
    m.sub->set(zmq::sockopt::linger, 0);
    if (curve) pr::make_curve_server(*m.sub, *curve);
    ep.state = pr::bind_and_resolve(*m.sub, cfg.state_endpoint);
    // ROUTER on its own thread: ping, stats and shutdown are answered there at once; each
    // other request carries its client's routing id, so a capture can wait for its frame
    // while the rest go on.
    m.control = std::make_unique<ControlRelay>(m.zmq_ctx, cfg.control_endpoint, control_limit, curve);
    ep.control = m.control->endpoint();
    if (!cfg.tap_endpoint.empty()) {
      m.tap = std::make_unique<zmq::socket_t>(m.zmq_ctx, zmq::socket_type::pub);
      m.tap->set(zmq::sockopt::sndhwm, 100000);
      // A full queue refuses (EAGAIN) instead of dropping in silence, so tap_dropped counts.
      m.tap->set(zmq::sockopt::xpub_nodrop, true);
      m.tap->set(zmq::sockopt::linger, 1000);
      if (curve) pr::make_curve_server(*m.tap, *curve);
      ep.tap = pr::bind_and_resolve(*m.tap, cfg.tap_endpoint);
    }
    m.inbox = std::make_unique<StateInbox>(*m.sub, state_limit, m.vctx,
                                           [&m](const std::string& why, uint64_t seq) { m.reject(why, true, seq); });
    m.inbox->set_on_accept([&m](const void* data, size_t size) { m.tap_publish(data, size); });
  } catch (const zmq::error_t& e) {
    return make_error(fmt::format("cannot bind {} / {}: {}", cfg.state_endpoint, cfg.control_endpoint, e.what()));
  }
  if (!cfg.endpoints_file.empty()) {
    const std::string json = fmt::format("{{\"state\": \"{}\", \"control\": \"{}\", \"tap\": \"{}\"}}\n", ep.state,
                                         ep.control, ep.tap);
    if (auto w = support::write_file_atomically(cfg.endpoints_file, json); !w) {
      return make_error(w.message());
    }
  }
  m.control->start(m.ping_text());
  m.control->publish_stats(m.stats_reply());
  if (on_ready) on_ready(ep);

  const auto period = cfg.fps > 0 ? std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / cfg.fps))
                                  : Clock::duration(std::chrono::milliseconds(100));
  auto next_frame = Clock::now();
  while (!stop_requested_ && !m.shutdown && !m.control->shutdown_requested()) {
    try {
      m.step(period, next_frame, stop_requested_);
    } catch (const zmq::error_t& e) {
      // Anything but EINTR (retried where it happens): logged and counted; the loop goes on
      // with its last good state, as after a bad message.
      m.reject(fmt::format("ZeroMQ: {}", e.what()), false, 0);
    }
  }
  // The control thread and its sockets, then the state socket, then the ZAP thread.
  m.control.reset();
  m.tap.reset();
  m.sub.reset();
  m.zap.reset();
  // GL objects go with the thread whose context they live in.
  m.renderer.reset();
  m.gl.reset();
  return {};
}

void Server::Impl::step(Clock::duration period, Clock::time_point& next_frame, const std::atomic<bool>& stop) {
  Impl& m = *this;
  const auto now = Clock::now();
  auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(next_frame - now);
  if (cfg.fps <= 0 && m.state_dirty) wait = std::chrono::milliseconds(0);
  if (!m.pending.empty()) {  // wake for the earliest capture deadline
    for (const PendingCapture& pc : m.pending)
      wait = std::min(wait, std::chrono::duration_cast<std::chrono::milliseconds>(pc.deadline - now) + std::chrono::milliseconds(1));
  }
  wait = std::clamp(wait, std::chrono::milliseconds(0), std::chrono::milliseconds(100));
  zmq::pollitem_t items[] = {{m.sub->handle(), 0, ZMQ_POLLIN, 0}, {m.control->render_socket().handle(), 0, ZMQ_POLLIN, 0}};
  try {
    zmq::poll(items, 2, wait);
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR) throw;
    if (stop) return;  // SIGTERM/SIGINT: stop() was called; leave without waiting
  }
  if (m.inbox->drain()) m.state_dirty = true;
  Peer peer;
  zmq::message_t req;
  int closed_fd = -1, handled = 0;
  for (int n = 0; n < kMaxRequestsPerTurn && !m.shutdown; ++n) {
    const ControlRelay::Event ev = m.control->next(&peer, &req, &closed_fd);
    if (ev == ControlRelay::Event::kNone) break;
    ++handled;
    if (ev == ControlRelay::Event::kDisconnect) {  // its client went: so do its waits
      m.captures_dropped +=
          std::erase_if(m.pending, [closed_fd](const PendingCapture& pc) { return pc.peer.fd == closed_fd; });
      continue;
    }
    // Nothing a request does may end the server: an exception (bad_alloc from a scene, a GL
    // error turned into one) becomes the request's error, and the state stays as it was.
    try {
      m.handle_request(peer, req);
    } catch (const zmq::error_t&) {
      throw;  // the socket itself: handled by the loop
    } catch (const std::exception& e) {
      m.send_error(peer, fmt::format("request failed: {} (nothing changed)", e.what()), 0);
    }
  }
  const auto t = Clock::now();
  // --fps 0 renders only for a new state (or scene, or lamps); a window also every 100 ms, so
  // that it repaints after being uncovered or resized.
  const bool due = cfg.fps > 0 ? t >= next_frame : (m.state_dirty || (m.gl->is_window() && t >= next_frame));
  if (due) {
    try {
      m.render_frame();
    } catch (const std::exception& e) {
      m.reject(fmt::format("render: {} (the previous frame stays)", e.what()), false, m.inbox->seq());
      m.state_dirty = false;
    }
    next_frame += period;
    if (next_frame < t) next_frame = t + (cfg.fps > 0 ? Clock::duration(0) : period);  // fell behind: no burst
    if (m.gl->should_close()) m.shutdown = true;
  }
  m.serve_captures();
  // What the control thread's stats answer shows: at once after a request (a client's stats
  // then sees what its request did), else at most 20 times a second, not on every turn.
  if (handled > 0 || t - m.stats_published >= std::chrono::milliseconds(50)) {
    m.control->publish_stats(m.stats_reply());
    m.stats_published = t;
  }
}

}  // namespace roadlux::visual_server
