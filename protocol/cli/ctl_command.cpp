// roadlux ctl: talk to a server's control socket.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "roadlux/protocol/cli.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/state_json.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/support/atomic_file.hpp"

namespace roadlux::protocol {
namespace {

struct CtlOptions {
  std::string endpoint = "tcp://127.0.0.1:5556";
  CurveClientConfig curve;
  double timeout_s = 5.0;
  // capture
  std::string capture_file;
  uint64_t min_seq = 0;
  // load-scene, set-state, upload-photometry
  std::string path;
  uint32_t lamp_id = 0;
  std::vector<double> mount;  // x,y,z m, yaw,pitch deg
  std::string beam = "low";
  bool traffic = false;
};

std::string reply_json(const v1::ControlReply& reply) {
  std::string out;
  google::protobuf::util::JsonPrintOptions opts;
  opts.add_whitespace = true;
  opts.preserve_proto_field_names = true;
  opts.always_print_primitive_fields = true;
  (void)google::protobuf::util::MessageToJsonString(reply, &out, opts);
  return out;
}


int call(const CtlOptions& o, const v1::ControlRequest& req, double extra_wait_s,
         const std::function<int(const v1::ControlReply&)>& on_ok) {
  zmq::context_t ctx;
  ControlClient client(ctx, o.endpoint, curve_client_keys_or_throw(o.curve, "ctl"));
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>((o.timeout_s + extra_wait_s) * 1000));
  auto reply = client.call(req, timeout);
  if (!reply) {
    fmt::print(stderr, "roadlux ctl: {}\n", reply.message());
    return 3;
  }
  if (!reply->ok()) {
    fmt::print(stderr, "roadlux ctl: server refused: {}\n", reply->error());
    return 1;
  }
  return on_ok(*reply);
}

int print_reply(const v1::ControlReply& r) {
  if (r.has_stats()) {
    // Numbers as JSON numbers (proto3's JSON mapping would print 64-bit counters as strings).
    const v1::Stats& s = r.stats();
    nlohmann::json j = {{"frames_rendered", s.frames_rendered()},
                              {"last_seq", s.last_seq()},
                              {"messages_received", s.messages_received()},
                              {"messages_rejected", s.messages_rejected()},
                              {"states_superseded", s.states_superseded()},
                              {"uptime_s", s.uptime_s()},
                              {"mean_frame_ms", s.mean_frame_ms()},
                              {"width", s.width()},
                              {"height", s.height()},
                              {"last_error", s.last_error()},
                              {"last_state_error", s.last_state_error()},
                              {"last_control_error", s.last_control_error()},
                              {"captures_waiting", s.captures_waiting()},
                              {"captures_dropped", s.captures_dropped()},
                              {"tap_dropped", s.tap_dropped()},
                              {"protocol_minor", s.protocol_minor()},
                              {"renderer", s.renderer()},
                              {"scene", s.scene()}};
    nlohmann::json passes = nlohmann::json::object();
    for (const auto& [name, p] : s.passes()) passes[name] = {{"gpu_ms", p.gpu_ms()}, {"frames", p.frames()}};
    j["passes"] = passes;
    j["variant"] = std::vector<std::string>(s.variant().begin(), s.variant().end());
    j["pass_timer"] = s.pass_timer();
    nlohmann::json programs = nlohmann::json::array();
    for (const auto& p : s.programs())
      programs.push_back({{"name", p.name()}, {"variant", std::vector<std::string>(p.variant().begin(), p.variant().end())},
                          {"compile_ms", p.compile_ms()}});
    j["programs"] = programs;
    nlohmann::json rejected = nlohmann::json::array();
    for (const auto& x : s.rejected())
      rejected.push_back({{"seq", x.seq()}, {"channel", x.channel()}, {"reason", x.reason()}, {"uptime_s", x.uptime_s()}});
    j["rejected"] = rejected;
    j["sun"] = {{"azimuth_rad", s.sun_azimuth_rad()}, {"elevation_rad", s.sun_elevation_rad()}, {"source", s.sun_source()}};
    j["ego_lamp_set"] = s.ego_lamp_set();
    j["ego_lamp_sets"] = std::vector<std::string>(s.ego_lamp_sets().begin(), s.ego_lamp_sets().end());
    j["materials_uploaded"] = std::vector<std::string>(s.materials_uploaded().begin(), s.materials_uploaded().end());
    fmt::print("{}\n", j.dump(2));
  } else if (r.result_case() == v1::ControlReply::kMessage) {
    fmt::print("{}\n", r.message());
  } else {
    fmt::print("{}", reply_json(r));
  }
  return 0;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw CLI::RuntimeError(fmt::format("roadlux ctl: cannot open {}", path), 2);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace

void add_ctl_command(CLI::App& app) {
  auto o = std::make_shared<CtlOptions>();
  auto* cmd = app.add_subcommand("ctl", "Talk to a running server's control socket");
  cmd->require_subcommand(1);
  cmd->add_option("--control", o->endpoint, "Control endpoint of the server")->capture_default_str();
  add_curve_client_options(*cmd, o->curve);
  cmd->add_option("--timeout", o->timeout_s, "Seconds to wait for the reply (and, for capture, for the frame)")
      ->capture_default_str();

  cmd->add_subcommand("ping", "Check that the server answers")->callback([o] {
    v1::ControlRequest req;
    req.mutable_ping();
    if (int rc = call(*o, req, 0, print_reply)) throw CLI::RuntimeError(rc);
  });
  cmd->add_subcommand("stats", "Print the server's counters as JSON")->callback([o] {
    v1::ControlRequest req;
    req.mutable_stats();
    if (int rc = call(*o, req, 0, print_reply)) throw CLI::RuntimeError(rc);
  });
  cmd->add_subcommand("shutdown", "Stop the server")->callback([o] {
    v1::ControlRequest req;
    req.mutable_shutdown();
    if (int rc = call(*o, req, 0, print_reply)) throw CLI::RuntimeError(rc);
  });

  cmd->add_subcommand("reset-seq", "Forget the newest state seq, so that a restarted simulator may start again at 1")
      ->callback([o] {
        v1::ControlRequest req;
        req.mutable_reset_sequence();
        if (int rc = call(*o, req, 0, print_reply)) throw CLI::RuntimeError(rc);
      });

  auto* cap = cmd->add_subcommand("capture", "Save a rendered frame: .png tone-mapped, .exr in cd/m2");
  cap->add_option("file", o->capture_file, "Output file (.png or .exr)")->required();
  cap->add_option("--min-seq", o->min_seq, "Wait for a frame rendered from state seq >= N");
  cap->add_option("--timeout", o->timeout_s, "Seconds to wait for that frame")->capture_default_str();
  cap->callback([o] {
    v1::ControlRequest req;
    auto* c = req.mutable_capture();
    c->set_min_seq(o->min_seq);
    c->set_timeout_s(o->timeout_s);
    const std::string ext = std::filesystem::path(o->capture_file).extension().string();
    if (ext == ".exr") c->set_format(v1::IMAGE_FORMAT_EXR);
    else if (ext == ".png") c->set_format(v1::IMAGE_FORMAT_PNG);
    else throw CLI::ValidationError(fmt::format("capture: {} must end in .png or .exr", o->capture_file));
    const int rc = call(*o, req, 5.0, [o](const v1::ControlReply& r) {
      if (!r.has_capture()) {
        fmt::print(stderr, "roadlux ctl: reply carries no image\n");
        return 1;
      }
      if (auto w = support::write_file_atomically(o->capture_file, r.capture().image()); !w)
        throw CLI::RuntimeError("roadlux ctl: " + w.message(), 2);
      // The frame's glare sources and veil, beside the image: F.exr -> F.json.
      const std::string side = std::filesystem::path(o->capture_file).replace_extension(".json").string();
      if (!r.capture().frame_json().empty())
        if (auto w = support::write_file_atomically(side, r.capture().frame_json() + "\n"); !w)
          throw CLI::RuntimeError("roadlux ctl: " + w.message(), 2);
      fmt::print("{} ({}x{}, frame {}, seq {}){}\n", o->capture_file, r.capture().width(), r.capture().height(),
                 r.capture().frame_index(), r.capture().seq(), r.capture().frame_json().empty() ? "" : ", " + side);
      return 0;
    });
    if (rc) throw CLI::RuntimeError(rc);
  });

  auto* load = cmd->add_subcommand("load-scene", "Load a scene file (a path inside the server's asset root)");
  load->add_option("path", o->path, "Scene file, relative to the asset root")->required();
  load->callback([o] {
    v1::ControlRequest req;
    req.mutable_load_scene()->set_path(o->path);
    if (int rc = call(*o, req, 0, print_reply)) throw CLI::RuntimeError(rc);
  });

  auto* set = cmd->add_subcommand("set-state", "Set the frame state from a proto3 JSON file");
  set->add_option("file", o->path, "FrameState as JSON")->required()->check(CLI::ExistingFile);
  set->callback([o] {
    auto state = state_from_json(slurp(o->path), o->path);
    if (!state) throw CLI::ValidationError(state.message());
    v1::ControlRequest req;
    *req.mutable_set_state()->mutable_state() = *state;
    if (int rc = call(*o, req, 0, print_reply)) throw CLI::RuntimeError(rc);
  });

  auto* up = cmd->add_subcommand("upload-photometry", "Send an IES or EULUMDAT file for a lamp");
  up->add_option("file", o->path, "Photometry (.ies or .ldt)")->required()->check(CLI::ExistingFile);
  up->footer(
      "The photometry replaces that of the unit's lamps of the beam (the lamp set's units: by default 0 = left, 1 = right);\n"
      "with --mount it also moves them, and adds a lamp to a unit that has none of that beam.\n"
      "Example: roadlux ctl --control tcp://127.0.0.1:5556 upload-photometry --lamp 0 --beam low my-lamp.ies");
  up->add_option("--lamp", o->lamp_id, "Headlamp unit id (as FrameState.headlamps[].id)")->capture_default_str();
  up->add_option("--beam", o->beam, "Which of the unit's beams: low or high")
      ->check(CLI::IsMember({"low", "high"}))->capture_default_str();
  up->add_flag("--traffic", o->traffic, "For the lamps every traffic vehicle carries instead of the ego vehicle's");
  up->add_option("--mount", o->mount, "Mounting X,Y,Z (m),YAW,PITCH (deg) in the vehicle frame; absent: the lamps stay where they are")
      ->delimiter(',')->expected(5);
  up->callback([o] {
    v1::ControlRequest req;
    auto* u = req.mutable_upload_photometry();
    u->set_lamp_id(o->lamp_id);
    u->set_beam(o->beam == "high" ? v1::BEAM_HIGH : v1::BEAM_LOW);
    u->set_traffic(o->traffic);
    const std::string ext = std::filesystem::path(o->path).extension().string();
    u->set_format(ext == ".ldt" || ext == ".LDT" ? v1::PHOTOMETRY_FORMAT_EULUMDAT : v1::PHOTOMETRY_FORMAT_IES);
    u->set_data(slurp(o->path));
    if (o->mount.size() == 5)
      set_pose({o->mount[0], o->mount[1], o->mount[2]}, {deg_to_rad(o->mount[3]), deg_to_rad(o->mount[4]), 0.0},
               u->mutable_vehicle_from_lamp());
    if (int rc = call(*o, req, 0, print_reply)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::protocol
