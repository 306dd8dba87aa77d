// roadlux record and roadlux replay: a drive to a .rlxr file and back onto a server.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/protocol/cli.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/scenarios/cli.hpp"
#include "roadlux/scenarios/recording.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/read_file.hpp"

namespace roadlux::scenarios {
namespace {

namespace pr = roadlux::protocol;
using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop(int) { g_stop = 1; }

struct RecordOptions {
  std::string endpoint = "tcp://127.0.0.1:5557";
  std::string out;
  double duration_s = 0;  // 0: until SIGINT/SIGTERM
  std::string scene;      // for the header's name and hash
  pr::CurveClientConfig curve;
  bool quiet = false;
};

int run_record(const RecordOptions& o) {
  RecordingHeader h;
  h.tool = "roadlux record";
  if (auto scene = name_scene(h, o.scene); !scene) throw CLI::RuntimeError("roadlux record: " + scene.message(), 2);
  const auto keys = pr::curve_client_keys_or_throw(o.curve, "record");
  zmq::context_t ctx;
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "");
  sub.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(kMaxRecordBytes));
  sub.set(zmq::sockopt::rcvhwm, 100000);
  sub.set(zmq::sockopt::linger, 0);
  if (keys) pr::make_curve_client(sub, keys->client, keys->server_public_key);
  sub.connect(o.endpoint);
  auto w = RecordingWriter::create(o.out, h);
  if (!w) throw CLI::RuntimeError("roadlux record: " + w.message(), 2);
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  const auto start = Clock::now();
  auto last_print = start;
  uint64_t skipped = 0;
  double last_sim = 0;
  while (!g_stop) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    if (o.duration_s > 0 && elapsed >= o.duration_s) break;
    zmq::pollitem_t item{sub.handle(), 0, ZMQ_POLLIN, 0};
    try {
      zmq::poll(&item, 1, std::chrono::milliseconds(100));
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;
      throw;
    }
    zmq::message_t msg;
    while (sub.recv(msg, zmq::recv_flags::dontwait)) {
      // The simulation time from the envelope (a request carries none: the last state's).
      auto d = pr::decode(msg.data(), msg.size(), kMaxRecordBytes);
      if (!d) {
        ++skipped;  // not an envelope: nothing a replay could send
        continue;
      }
      if (d->body_case() == v1::Envelope::kState) last_sim = d->sim_time_s();
      if (auto a = (*w)->append(last_sim, std::string_view(static_cast<const char*>(msg.data()), msg.size())); !a)
        throw CLI::RuntimeError("roadlux record: " + a.message(), 2);
    }
    if (!o.quiet && Clock::now() - last_print > std::chrono::milliseconds(500)) {
      last_print = Clock::now();
      const double t = std::chrono::duration<double>(last_print - start).count();
      fmt::print(stderr, "\rroadlux record: {} records, {:.1f}/s, {:.2f} MB, {:.0f} s{}   ", (*w)->records(), (*w)->records() / std::max(t, 1e-9),
                 (*w)->bytes() / 1e6, t, skipped ? fmt::format(", {} undecodable skipped", skipped) : "");
    }
  }
  (void)(*w)->sync();
  if (!o.quiet) fmt::print(stderr, "\n");
  fmt::print("{}: {} records, {:.2f} MB{}\n", o.out, (*w)->records(), (*w)->bytes() / 1e6,
             skipped ? fmt::format(" ({} undecodable messages skipped)", skipped) : "");
  return 0;
}

struct ReplayOptions {
  std::string file;
  std::string endpoint = "tcp://127.0.0.1:5555";
  std::string control;  // needed for control records, --speed 0 and --capture
  double speed = 1.0;
  double from_s = -INFINITY, to_s = INFINITY;
  bool loop = false;
  bool step = false;        // one state per line on stdin
  std::string capture_dir;  // EXR of every state's frame
  std::string pacing_json;  // pacing errors, for the benchmark
  pr::CurveClientConfig curve;
  double wait_s = 5.0;
  bool quiet = false;
};

int run_replay(const ReplayOptions& o) {
  auto scan = read_recording(o.file, true);
  if (!scan) throw CLI::RuntimeError("roadlux replay: " + scan.message(), 2);
  if (scan->torn_tail)
    fmt::print(stderr, "roadlux replay: {}: record {} at offset {}: {}; replaying the {} records before it\n", o.file,
               scan->tail_record, scan->tail_offset, scan->tail_problem, scan->records.size());
  if ((o.speed == 0 || !o.capture_dir.empty()) && o.control.empty())
    throw CLI::ValidationError("replay: --speed 0 and --capture wait for the server's frames: give --control EP");
  const auto keys = pr::curve_client_keys_or_throw(o.curve, "replay");
  zmq::context_t ctx;
  pr::StatePublisher pub(ctx, o.endpoint, false, keys);
  if (!pub.wait_for_subscriber(std::chrono::milliseconds(static_cast<int64_t>(o.wait_s * 1000))))
    throw CLI::RuntimeError(fmt::format("roadlux replay: no server subscribed at {} within {} s", o.endpoint, o.wait_s), 2);
  std::optional<pr::ControlClient> control;
  if (!o.control.empty()) control.emplace(ctx, o.control, keys);
  if (!o.capture_dir.empty()) std::filesystem::create_directories(o.capture_dir);
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);

  // The records inside the window; a replay renumbers the states' seq (1, 2, ...) and first
  // sends reset_sequence when it has the control socket, so that it may start again, loop, or
  // follow another drive on the same server.
  std::vector<const Record*> window;
  for (const Record& r : scan->records)
    if (r.sim_time_s >= o.from_s && r.sim_time_s <= o.to_s) window.push_back(&r);
  if (window.empty()) throw CLI::RuntimeError(fmt::format("roadlux replay: no record between {} and {} s", o.from_s, o.to_s), 2);
  auto call = [&](const v1::ControlRequest& req, double timeout_s) {
    auto r = control->call(req, std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
    if (!r) throw CLI::RuntimeError("roadlux replay: " + r.message(), 3);
    return *r;
  };
  std::vector<double> pacing_ms;
  uint64_t seq = 0, states = 0, requests = 0, skipped = 0;
  for (int pass = 0; !g_stop && (pass == 0 || o.loop); ++pass) {
    // With the control socket the server forgets the last pass's seqs and each pass starts at
    // 1; without it the numbering goes on, or the server would refuse a loop's second pass.
    if (control) {
      v1::ControlRequest reset;
      reset.mutable_reset_sequence();
      (void)call(reset, 5);
      seq = 0;
    }
    const double t0 = window.front()->sim_time_s;
    const auto wall0 = Clock::now();
    for (const Record* r : window) {
      if (g_stop) break;
      auto d = pr::decode(r->bytes.data(), r->bytes.size(), kMaxRecordBytes);
      if (!d) {
        ++skipped;
        continue;
      }
      if (o.step && d->body_case() == v1::Envelope::kState) {
        // Advance by hand: one state per line on stdin (Enter in a terminal, or a line from
        // the program driving the replay); end of input ends the replay.
        if (!o.quiet) fmt::print(stderr, "roadlux replay: state {} at {:.3f} s: Enter for the next\n", seq + 1, r->sim_time_s);
        std::string line;
        if (!std::getline(std::cin, line)) {
          g_stop = 1;
          break;
        }
      } else if (o.speed > 0) {
        const auto due = wall0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>((r->sim_time_s - t0) / o.speed));
        std::this_thread::sleep_until(due);
        if (d->body_case() == v1::Envelope::kState)
          pacing_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - due).count());
      }
      if (d->body_case() == v1::Envelope::kRequest) {
        if (!control) {
          ++skipped;  // without --control a control record cannot be replayed
          continue;
        }
        v1::ControlReply rep = call(d->request(), 60);
        if (!rep.ok()) fmt::print(stderr, "roadlux replay: a recorded request was refused: {}\n", rep.error());
        ++requests;
        continue;
      }
      if (d->body_case() != v1::Envelope::kState) {
        ++skipped;
        continue;
      }
      // Protobuf merges concatenated messages: the recorded bytes, then the new seq.
      v1::Envelope renumber;
      renumber.set_seq(++seq);
      pub.publish_bytes(r->bytes + pr::encode(renumber));
      ++states;
      if (o.speed == 0 || !o.capture_dir.empty()) {
        v1::ControlRequest cap;
        cap.mutable_capture()->set_min_seq(seq);
        cap.mutable_capture()->set_timeout_s(30);
        cap.mutable_capture()->set_format(o.capture_dir.empty() ? v1::IMAGE_FORMAT_NONE : v1::IMAGE_FORMAT_EXR);
        v1::ControlReply rep = call(cap, 35);
        if (!rep.ok()) throw CLI::RuntimeError("roadlux replay: capture: " + rep.error(), 3);
        if (!o.capture_dir.empty()) {
          const auto f = std::filesystem::path(o.capture_dir) / fmt::format("frame_{:06d}.exr", states);
          if (auto wr = support::write_file_atomically(f, rep.capture().image()); !wr) throw CLI::RuntimeError(wr.message(), 2);
        }
      }
    }
    if (!o.quiet) fmt::print(stderr, "roadlux replay: pass {}: up to seq {}{}\n", pass + 1, seq, o.loop ? " (looping; Ctrl-C stops)" : "");
  }
  std::sort(pacing_ms.begin(), pacing_ms.end());
  auto pct = [&](double q) { return pacing_ms.empty() ? 0.0 : pacing_ms[static_cast<size_t>(q * (pacing_ms.size() - 1))]; };
  fmt::print("{}: {} states, {} control requests replayed{}; pacing late by p50 {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms\n", o.file,
             states, requests, skipped ? fmt::format(", {} records skipped", skipped) : "", pct(0.5), pct(0.99), pct(1.0));
  if (!o.pacing_json.empty()) {
    const nlohmann::json j = {{"states", states}, {"p50_ms", pct(0.5)}, {"p99_ms", pct(0.99)}, {"max_ms", pct(1.0)}, {"speed", o.speed}};
    if (auto wr = support::write_file_atomically(o.pacing_json, j.dump(2) + "\n"); !wr) throw CLI::RuntimeError(wr.message(), 2);
  }
  return 0;
}

}  // namespace

Result<void> name_scene(RecordingHeader& header, const std::string& scene_path) {
  if (scene_path.empty()) return {};
  auto text = support::read_regular_file(scene_path, kMaxSceneFileBytes, "scene file");
  if (!text) return text.error();
  auto s = parse_scene(*text, scene_path);
  if (!s) return s.error();
  header.scene_name = s->name;
  header.scene_hash = fmt::format("crc32c:{:08x}", crc32c(text->data(), text->size()));
  return {};
}

void add_record_replay_commands(CLI::App& app) {
  auto r = std::make_shared<RecordOptions>();
  auto* rec = app.add_subcommand("record", "Record a state stream (and the control requests a server taps) to a .rlxr file");
  rec->footer(
      "EP is a publisher's endpoint: a server's --tap (every state it accepted and every request that changed what it\n"
      "renders) or a simulator's own PUB socket. Ends after --duration, or on Ctrl-C / SIGTERM; a SIGKILL loses at most\n"
      "the record being written (roadlux scenario repair cuts such a tail).\n"
      "Example: roadlux record --connect tcp://127.0.0.1:5557 -o drive.rlxr --duration 60");
  rec->add_option("--connect", r->endpoint, "Endpoint of the publisher to record")->capture_default_str();
  rec->add_option("-o,--out", r->out, "Recording to create (never overwritten)")->required();
  rec->add_option("--duration", r->duration_s, "Stop after this many seconds (default: at Ctrl-C)")->check(CLI::PositiveNumber);
  rec->add_option("--scene", r->scene, "Scene file of the drive, for the header's name and hash")->check(CLI::ExistingFile);
  rec->add_flag("--quiet", r->quiet, "No progress line");
  pr::add_curve_client_options(*rec, r->curve);
  rec->callback([r] {
    if (int rc = run_record(*r)) throw CLI::RuntimeError(rc);
  });

  auto p = std::make_shared<ReplayOptions>();
  auto* rep = app.add_subcommand("replay", "Publish a recording to a server's state endpoint, paced by its simulation time");
  rep->footer(
      "States are renumbered (seq 1, 2, ...) and, with --control, preceded by reset_sequence, so a replay may follow any\n"
      "other drive. Recorded control requests (load-scene, upload-photometry, ...) need --control.\n"
      "Example: roadlux replay drive.rlxr --connect tcp://127.0.0.1:5555 --control tcp://127.0.0.1:5556 --speed 2");
  rep->add_option("file", p->file, "Recording (.rlxr)")->required()->check(CLI::ExistingFile);
  rep->add_option("--connect", p->endpoint, "The server's state endpoint (as for send)")->capture_default_str();
  rep->add_option("--control", p->control, "The server's control endpoint (recorded requests, --speed 0, --capture)");
  rep->add_option("--speed", p->speed, "Simulation seconds per wall second; 0: as fast as the server renders")
      ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  rep->add_option("--from", p->from_s, "First simulation time to replay, s");
  rep->add_option("--to", p->to_s, "Last simulation time to replay, s");
  rep->add_flag("--loop", p->loop, "Start again at the end, until Ctrl-C");
  rep->add_flag("--step", p->step, "Advance one state per line read on stdin (Enter), instead of by the clock");
  rep->add_option("--capture", p->capture_dir, "Write the frame of every state to DIR/frame_NNNNNN.exr (cd/m2)");
  rep->add_option("--pacing-json", p->pacing_json, "Write the pacing errors (p50, p99, max ms) to this JSON file");
  rep->add_option("--wait", p->wait_s, "Wait this long for the server to subscribe, s")->capture_default_str();
  rep->add_flag("--quiet", p->quiet, "No progress lines");
  pr::add_curve_client_options(*rep, p->curve);
  rep->callback([p] {
    if (int rc = run_replay(*p)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::scenarios
