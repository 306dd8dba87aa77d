#include "roadlux/visual_server/server.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <numeric>
#include <optional>

#include <fmt/format.h>
#include <zmq.hpp>

#include "roadlux/headlamps/photometry_io.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/protocol/validate.hpp"
#include "frame_capture.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "roadlux/visual_server/gl_context.hpp"
#include "roadlux/visual_server/renderer.hpp"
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

// ZeroMQ calls are retried when a signal interrupts them (EINTR): SIGTERM during a poll must
// end the loop through stop(), never abort it.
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

struct PendingCapture {
  uint64_t min_seq = 0;
  v1::ImageFormat format = v1::IMAGE_FORMAT_PNG;
  Clock::time_point deadline;
};

}  // namespace

struct Server::Impl {
  ServerConfig cfg;
  zmq::context_t zmq_ctx;
  std::unique_ptr<zmq::socket_t> sub, rep;
  std::unique_ptr<GlContext> gl;
  std::unique_ptr<Renderer> renderer;
  std::unique_ptr<StateInbox> inbox;
  VehicleLamps lamps;
  pr::ValidationContext vctx;
  RateLimitedLog stream_log, control_log;

  // The frame rendered from the newest good state.
  bool state_dirty = true;
  uint64_t rendered_seq = 0;
  uint64_t frames = 0;
  double last_render_ms = 0;
  std::deque<double> frame_ms;

  uint64_t rejected = 0;
  std::string last_error;
  std::string scene_name;
  Clock::time_point started = Clock::now();
  std::optional<PendingCapture> pending;
  SunPosition last_sun{};
  std::string last_sun_source = "none (no frame yet)";
  bool shutdown = false;

  void reject(const std::string& why, bool on_stream) {
    ++rejected;
    last_error = why;
    (on_stream ? stream_log : control_log).log(fmt::format("rejected {}: {}", on_stream ? "state" : "request", why), cfg.quiet);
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
    for (const ProgramTiming& p : renderer->program_timings()) {
      auto* ps = s->add_programs();
      ps->set_name(p.name);
      for (const std::string& n : variant_names(p.variant)) ps->add_variant(n);
      ps->set_compile_ms(p.compile_ms);
    }
    return r;
  }

  void send_reply(const v1::ControlReply& reply) {
    v1::Envelope env = pr::make_envelope(rendered_seq);
    *env.mutable_reply() = reply;
    const std::string bytes = pr::encode(env);
    retry_eintr([&] { return rep->send(zmq::buffer(bytes), zmq::send_flags::none); });
  }

  void send_error(const std::string& why) {
    reject(why, false);
    v1::ControlReply r;
    r.set_ok(false);
    r.set_error(why);
    send_reply(r);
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
      send_error("capture failed: " + bytes.message());
      return;
    }
    c->set_image(std::move(*bytes));
    c->set_frame_json(renderer->glare_report_json());
    send_reply(r);
  }

  std::optional<std::string> resolve_asset(const std::string& path, std::string* why) const {
    namespace fs = std::filesystem;
    const fs::path p(path);
    if (p.is_absolute()) {
      *why = fmt::format("{}: absolute paths are not accepted; give a path inside the asset root {}", path, cfg.asset_root);
      return std::nullopt;
    }
    std::error_code ec;
    const fs::path root = fs::weakly_canonical(fs::absolute(cfg.asset_root), ec);
    const fs::path full = fs::weakly_canonical(root / p, ec);
    const auto rel = full.lexically_relative(root);
    if (rel.empty() || *rel.begin() == "..") {
      *why = fmt::format("{}: resolves outside the asset root {}", path, root.string());
      return std::nullopt;
    }
    return full.string();
  }

  void handle_request(const zmq::message_t& msg) {
    const size_t limit = cfg.max_control_bytes ? cfg.max_control_bytes : pr::kMaxControlMessageBytes;
    auto d = pr::decode(msg.data(), msg.size(), limit);
    if (!d) return send_error(d.message());
    if (d->body_case() != v1::Envelope::kRequest)
      return send_error("the control socket takes ControlRequest envelopes only");
    auto problems = pr::validate_envelope(*d, vctx);
    if (!problems.empty()) return send_error(pr::format_problems(problems));
    const v1::ControlRequest& req = d->request();
    v1::ControlReply ok;
    ok.set_ok(true);
    switch (req.request_case()) {
      case v1::ControlRequest::kPing:
        ok.set_message(fmt::format("pong: roadlux {} protocol v{}, {}x{}, {}", ROADLUX_VERSION, pr::kProtocolVersion,
                                   cfg.width, cfg.height, gl->description()));
        return send_reply(ok);
      case v1::ControlRequest::kStats:
        return send_reply(stats_reply());
      case v1::ControlRequest::kSetState:
        inbox->set(req.set_state().state(), d->seq());
        state_dirty = true;
        ok.set_message(fmt::format("state set (seq {})", inbox->seq()));
        return send_reply(ok);
      case v1::ControlRequest::kCapture: {
        PendingCapture pc;
        pc.min_seq = req.capture().min_seq();
        pc.format = req.capture().format() == v1::IMAGE_FORMAT_UNSPECIFIED ? v1::IMAGE_FORMAT_PNG : req.capture().format();
        const double timeout_s = req.capture().timeout_s() > 0 ? req.capture().timeout_s() : 5.0;
        pc.deadline = Clock::now() + std::chrono::microseconds(static_cast<int64_t>(timeout_s * 1e6));
        if (frames > 0 && rendered_seq >= pc.min_seq)
          return reply_capture(pc);
        pending = pc;  // answered once a frame from seq >= min_seq exists, or at the deadline
        return;
      }
      case v1::ControlRequest::kLoadScene: {
        std::string why;
        auto full = resolve_asset(req.load_scene().path(), &why);
        if (!full) return send_error(why);
        auto scene = scenarios::load_scene_file(*full);
        if (!scene) return send_error(scene.message());  // the current scene stays
        auto scene_lamps = VehicleLamps::for_scene(*scene);
        if (!scene_lamps) return send_error(fmt::format("{}: lamps: {}", req.load_scene().path(), scene_lamps.message()));
        if (auto set = renderer->set_scene(*scene); !set) return send_error(set.message());
        use_lamps(std::move(*scene_lamps));
        scene_name = scene->name;
        state_dirty = true;
        ok.set_message(fmt::format("scene {} loaded from {}", scene->name, req.load_scene().path()));
        return send_reply(ok);
      }
      case v1::ControlRequest::kUploadPhotometry: {
        auto done = upload_photometry(req.upload_photometry());
        if (!done) return send_error("upload_photometry: " + done.message());
        ok.set_message(*done);
        return send_reply(ok);
      }
      case v1::ControlRequest::kShutdown:
        shutdown = true;
        ok.set_message("shutting down");
        return send_reply(ok);
      case v1::ControlRequest::REQUEST_NOT_SET:
        break;
    }
    send_error("empty request");
  }

  void use_lamps(VehicleLamps next) {
    lamps = std::move(next);
    renderer->set_lamps(lamps);
    vctx.known_lamp_ids = lamps.ego_units();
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
    FrameInputs in = frame_inputs_from_state(inbox->state(), renderer->scene(), lamps, cfg.width, cfg.height);
    if (cfg.adaptation_cd_m2) in.exposure = exposure_for_adaptation(*cfg.adaptation_cd_m2);
    last_sun = in.sun;
    last_sun_source = in.sun_source;
    auto rendered = renderer->render(in, true);
    if (!rendered) {
      reject("render: " + rendered.message(), false);  // the previous frame stays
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
  auto gl = cfg.window ? create_window_context(cfg.width, cfg.height, "roadlux") : create_headless_context(cfg.width, cfg.height);
  if (!gl) return gl.error();
  m.gl = std::move(*gl);
  auto renderer = Renderer::create(cfg.width, cfg.height, scene);
  if (!renderer) {
    return make_error(renderer.message());
  }
  m.renderer = std::move(*renderer);
  auto scene_lamps = VehicleLamps::for_scene(scene);
  if (!scene_lamps) return make_error(fmt::format("{}: lamps: {}", scene.source, scene_lamps.message()));
  m.use_lamps(std::move(*scene_lamps));
  Endpoints ep;
  try {
    m.sub = std::make_unique<zmq::socket_t>(m.zmq_ctx, zmq::socket_type::sub);
    m.sub->set(zmq::sockopt::subscribe, "");
    m.sub->set(zmq::sockopt::maxmsgsize, pr::kTransportMaxMessageBytes);
    m.sub->set(zmq::sockopt::rcvhwm, 1000);
    m.sub->set(zmq::sockopt::linger, 0);
    ep.state = pr::bind_and_resolve(*m.sub, cfg.state_endpoint);
    m.rep = std::make_unique<zmq::socket_t>(m.zmq_ctx, zmq::socket_type::rep);
    m.rep->set(zmq::sockopt::maxmsgsize, pr::kTransportMaxMessageBytes);
    m.rep->set(zmq::sockopt::linger, 0);
    ep.control = pr::bind_and_resolve(*m.rep, cfg.control_endpoint);
    const size_t limit = cfg.max_state_bytes ? cfg.max_state_bytes : pr::kMaxStateMessageBytes;
    m.inbox = std::make_unique<StateInbox>(*m.sub, limit, [&m](const std::string& why) { m.reject(why, true); });
  } catch (const zmq::error_t& e) {
    return make_error(fmt::format("cannot bind {} / {}: {}", cfg.state_endpoint, cfg.control_endpoint, e.what()));
  }
  if (!cfg.endpoints_file.empty()) {
    const std::string json = fmt::format("{{\"state\": \"{}\", \"control\": \"{}\"}}\n", ep.state, ep.control);
    if (auto w = support::write_file_atomically(cfg.endpoints_file, json); !w) {
      return make_error(w.message());
    }
  }
  if (on_ready) on_ready(ep);

  const auto period = cfg.fps > 0 ? std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / cfg.fps))
                                  : Clock::duration(std::chrono::milliseconds(100));
  auto next_frame = Clock::now();
  while (!stop_requested_ && !m.shutdown) {
    try {
      m.step(period, next_frame, stop_requested_);
    } catch (const zmq::error_t& e) {
      // Anything but EINTR (retried where it happens): logged and counted; the loop goes on
      // with its last good state, as after a bad message.
      m.reject(fmt::format("ZeroMQ: {}", e.what()), false);
    }
  }
  // GL objects go with the thread whose context they live in.
  m.renderer.reset();
  m.gl.reset();
  return {};
}

void Server::Impl::step(Clock::duration period, Clock::time_point& next_frame, const std::atomic<bool>& stop) {
  Impl& m = *this;
  {
    const auto now = Clock::now();
    auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(next_frame - now);
    if (cfg.fps <= 0 && m.state_dirty) wait = std::chrono::milliseconds(0);
    wait = std::clamp(wait, std::chrono::milliseconds(0), std::chrono::milliseconds(100));
    zmq::pollitem_t items[] = {{m.sub->handle(), 0, ZMQ_POLLIN, 0}, {m.rep->handle(), 0, ZMQ_POLLIN, 0}};
    // While a capture waits for its frame the REP socket must not take another request.
    try {
      zmq::poll(items, m.pending ? 1 : 2, wait);
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      if (stop) return;  // SIGTERM/SIGINT: stop() was called; leave without waiting
    }
    if (m.inbox->drain()) m.state_dirty = true;
    if (!m.pending) {
      zmq::message_t req;
      if (retry_eintr([&] { return m.rep->recv(req, zmq::recv_flags::dontwait); })) m.handle_request(req);
    }
    const auto t = Clock::now();
    const bool due = cfg.fps > 0 ? t >= next_frame : (m.state_dirty || t >= next_frame);
    if (due) {
      m.render_frame();
      next_frame += period;
      if (next_frame < t) next_frame = t + (cfg.fps > 0 ? Clock::duration(0) : period);  // fell behind: no burst
      if (m.gl->should_close()) m.shutdown = true;
    }
    if (m.pending) {
      if (m.frames > 0 && m.rendered_seq >= m.pending->min_seq) {
        m.reply_capture(*m.pending);
        m.pending.reset();
      } else if (Clock::now() >= m.pending->deadline) {
        m.send_error(fmt::format("capture: no frame from seq >= {} before the timeout (newest state seq {}, rendered {})",
                                 m.pending->min_seq, m.inbox->seq(), m.rendered_seq));
        m.pending.reset();
      }
    }
  }
}

}  // namespace roadlux::visual_server
