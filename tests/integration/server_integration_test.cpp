// Integration tests: real `roadlux` processes on ephemeral loopback ports.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <thread>

#include <signal.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "../support/image_metrics.hpp"
#include "../support/process.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/scenarios/recording.hpp"
#include "roadlux/visual_server/image_io.hpp"

namespace fs = std::filesystem;
namespace pr = roadlux::protocol;
namespace v1 = roadlux::v1;
using roadlux::testing::CommandResult;
using roadlux::testing::Process;
using roadlux::testing::run_command;
using namespace std::chrono_literals;

namespace {

const std::string kRoadlux = ROADLUX_EXE;

// A `roadlux serve` process on free ports, and helpers to talk to it with the CLI.
class ServerProcess {
 public:
  explicit ServerProcess(const std::string& name, std::vector<std::string> extra = {}) {
    dir_ = fs::path(::testing::TempDir()) / ("roadlux-it-" + name + "-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const std::string endpoints = (dir_ / "endpoints.json").string();
    fs::remove(endpoints);
    std::vector<std::string> args{kRoadlux, "serve", "--headless", "--size", "320x240", "--state-bind", "tcp://127.0.0.1:*",
                                  "--control", "tcp://127.0.0.1:*", "--endpoints-file", endpoints};
    if (std::find(extra.begin(), extra.end(), "--fps") == extra.end()) extra.insert(extra.end(), {"--fps", "30"});
    args.insert(args.end(), extra.begin(), extra.end());
    proc_ = std::make_unique<Process>(args, (dir_ / "serve.log").string());
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    while (!fs::exists(endpoints) && proc_->running() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(20ms);
    if (!fs::exists(endpoints)) return;
    const auto j = nlohmann::json::parse(roadlux::testing::read_text_file(endpoints));
    state_ = j.at("state");
    control_ = j.at("control");
  }
  bool ok() const { return !state_.empty(); }
  std::string log() const { return roadlux::testing::read_text_file((dir_ / "serve.log").string()); }
  const std::string& state() const { return state_; }
  const std::string& control() const { return control_; }
  fs::path file(const std::string& name) const { return dir_ / name; }
  Process& process() { return *proc_; }

  CommandResult ctl(std::vector<std::string> verb) const {
    std::vector<std::string> args{kRoadlux, "ctl", "--control", control_};
    args.insert(args.end(), verb.begin(), verb.end());
    return run_command(args, 30s);
  }
  CommandResult send(std::vector<std::string> flags) const {
    std::vector<std::string> args{kRoadlux, "send", "--connect", state_};
    args.insert(args.end(), flags.begin(), flags.end());
    return run_command(args, 30s);
  }
  nlohmann::json stats() const {
    const auto r = ctl({"stats"});
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return nlohmann::json::parse(r.output);
  }
  // `send` of a base state's flags with --seq and more flags; expects success.
  void send_seq(const std::vector<std::string>& base, int seq, const std::vector<std::string>& more) const {
    std::vector<std::string> f = base;
    f.insert(f.end(), {"--seq", std::to_string(seq)});
    f.insert(f.end(), more.begin(), more.end());
    const auto r = send(f);
    EXPECT_EQ(r.exit_code, 0) << r.output;
  }
  // The frame of state seq or newer as an EXR in the server's folder, read back in cd/m2.
  roadlux::visual_server::LinearImage capture_exr(int seq, const std::string& name) const {
    const std::string exr = file(name).string();
    const auto r = ctl({"capture", exr, "--min-seq", std::to_string(seq)});
    EXPECT_EQ(r.exit_code, 0) << r.output;
    auto im = roadlux::visual_server::read_image_linear(exr);
    EXPECT_TRUE(im) << im.message();
    return im ? *im : roadlux::visual_server::LinearImage{};
  }

 private:
  fs::path dir_;
  std::unique_ptr<Process> proc_;
  std::string state_, control_;
};

#define START_SERVER(var, name)                      \
  ServerProcess var(name);                           \
  ASSERT_TRUE(var.ok()) << "server did not start:\n" << var.log()

uint64_t as_u64(const nlohmann::json& j, const char* key) {
  const auto& v = j.at(key);
  EXPECT_TRUE(v.is_number_unsigned()) << key << " should be a JSON number: " << v.dump();
  return v.is_number_unsigned() ? v.get<uint64_t>() : 0;
}

}  // namespace

TEST(ServerIntegrationTest, ContractCommandsWork) {
  START_SERVER(server, "contract");
  auto ping = server.ctl({"ping"});
  ASSERT_EQ(ping.exit_code, 0) << ping.output;
  EXPECT_NE(ping.output.find("pong"), std::string::npos);

  auto sent = server.send({"--seq", "5", "--pose", "20,-1.75,0", "--ypr", "0,0,0"});
  ASSERT_EQ(sent.exit_code, 0) << sent.output;
  const std::string png = server.file("frame.png").string();
  auto cap = server.ctl({"capture", png, "--min-seq", "5", "--timeout", "10"});
  ASSERT_EQ(cap.exit_code, 0) << cap.output << server.log();
  auto img = roadlux::visual_server::read_image_linear(png);
  ASSERT_TRUE(img) << img.message();
  EXPECT_EQ(img->width, 320);
  EXPECT_EQ(img->height, 240);

  const auto st = server.stats();
  EXPECT_GE(as_u64(st, "frames_rendered"), 1u);
  EXPECT_EQ(as_u64(st, "last_seq"), 5u);
  EXPECT_EQ(as_u64(st, "messages_rejected"), 0u);

  auto down = server.ctl({"shutdown"});
  EXPECT_EQ(down.exit_code, 0) << down.output;
  EXPECT_EQ(server.process().wait(10s), 0) << server.log();
}

TEST(ServerIntegrationTest, SendDoesNotLoseItsMessageToTheSlowJoiner) {
  START_SERVER(server, "slowjoiner");
  // Each send is a fresh process whose first and only message must arrive.
  for (int seq = 1; seq <= 5; ++seq) {
    auto sent = server.send({"--seq", std::to_string(seq), "--pose", std::to_string(10 * seq) + ",-1.75,0"});
    ASSERT_EQ(sent.exit_code, 0) << sent.output;
    auto cap = server.ctl({"capture", server.file("f.png").string(), "--min-seq", std::to_string(seq), "--timeout", "5"});
    ASSERT_EQ(cap.exit_code, 0) << "seq " << seq << ": " << cap.output;
  }
}

TEST(ServerIntegrationTest, YawMovesTheVanishingPointSideways) {
  START_SERVER(server, "yaw");
  auto column = [&](int seq, const std::string& yaw) {
    auto sent = server.send({"--seq", std::to_string(seq), "--pose", "50,-1.75,0", "--ypr", yaw + ",0,0", "--sun", "180,40"});
    EXPECT_EQ(sent.exit_code, 0) << sent.output;
    const std::string exr = server.file("yaw" + std::to_string(seq) + ".exr").string();
    auto cap = server.ctl({"capture", exr, "--min-seq", std::to_string(seq)});
    EXPECT_EQ(cap.exit_code, 0) << cap.output;
    auto img = roadlux::visual_server::read_image_linear(exr);
    EXPECT_TRUE(img) << img.message();
    return img ? roadlux::testing::grey_column(img->rgb, img->width, 122, 135) : -1.0;
  };
  const double straight = column(1, "0"), left = column(2, "5"), right = column(3, "-5");
  ASSERT_GT(straight, 0);
  // 320x240 with a 45 deg vertical field of view: f = 120 / tan(22.5 deg) = 290 px, and a
  // 5 deg yaw moves the far road by f tan(5 deg) = 25 px.
  EXPECT_NEAR(left - straight, 25.0, 8.0);
  EXPECT_NEAR(right - straight, -25.0, 8.0);
}

TEST(ServerIntegrationTest, GarbageIsRejectedAndTheLastGoodStateStays) {
  START_SERVER(server, "garbage");
  auto good = server.send({"--seq", "10", "--pose", "30,-1.75,0"});
  ASSERT_EQ(good.exit_code, 0) << good.output;
  ASSERT_EQ(server.ctl({"capture", server.file("a.png").string(), "--min-seq", "10"}).exit_code, 0);
  const uint64_t frames_before = as_u64(server.stats(), "frames_rendered");

  zmq::context_t ctx;
  pr::StatePublisher pub(ctx, server.state());
  ASSERT_TRUE(pub.wait_for_subscriber(10s));
  int bad = 0;
  std::mt19937 rng(7);
  std::string junk(500, '\0');
  for (auto& c : junk) c = static_cast<char>(rng());
  pub.publish_bytes(junk), ++bad;                               // random bytes
  roadlux::v1::Envelope env = pr::make_envelope(11);
  pr::set_pose({40, -1.75, 0}, {}, env.mutable_state()->mutable_ego_pose());
  const std::string whole = pr::encode(env);
  pub.publish_bytes(whole.substr(0, whole.size() - 7)), ++bad;  // truncated protobuf
  roadlux::v1::Envelope v2 = env;
  v2.set_protocol_version(2);
  pub.publish(v2), ++bad;                                       // wrong version
  roadlux::v1::Envelope nan = env;
  nan.set_seq(12);
  nan.mutable_state()->mutable_ego_pose()->mutable_position()->set_x(std::numeric_limits<double>::quiet_NaN());
  pub.publish(nan), ++bad;                                      // NaN in a pose
  roadlux::v1::Envelope not_unit = env;
  not_unit.set_seq(13);
  not_unit.mutable_state()->mutable_ego_pose()->mutable_orientation()->set_w(0.5);
  pub.publish(not_unit), ++bad;                                 // non-unit quaternion
  roadlux::v1::Envelope stale = env;
  stale.set_seq(9);
  pub.publish(stale), ++bad;                                    // seq below the newest (10)
  roadlux::v1::Envelope zero = env;
  zero.set_seq(0);
  pub.publish(zero), ++bad;                                     // seq 0
  // 100 MB: ZMQ_MAXMSGSIZE (the 1 MiB limit) makes ZeroMQ drop it and close the connection
  // before buffering it, so it is not counted; the server must simply go on. Sent last, since
  // what follows on the same connection could be lost with it.
  pub.publish_bytes(std::string(100u << 20, 'x'));

  // Control: random bytes, an envelope without a request, a request no verb of which is set.
  pr::ControlClient raw(ctx, server.control());
  auto r1 = raw.call_bytes(junk, 10s);
  ASSERT_TRUE(r1) << r1.message();
  auto d1 = pr::decode(r1->data(), r1->size(), pr::kTransportMaxMessageBytes);
  ASSERT_TRUE(d1);
  EXPECT_FALSE(d1->reply().ok());
  EXPECT_FALSE(d1->reply().error().empty());
  ++bad;
  // A verb this server does not know: field 99 of ControlRequest (wire tag 99<<3|2 = 0x9a 0x06).
  roadlux::v1::Envelope unknown_verb = pr::make_envelope(1);
  unknown_verb.mutable_request();
  std::string bytes = pr::encode(unknown_verb);
  ASSERT_EQ(static_cast<unsigned char>(bytes[bytes.size() - 2]), 0x5a);  // field 11 (request), length 0
  bytes.back() = 3;
  bytes += std::string("\x9a\x06\x00", 3);
  auto r2 = raw.call_bytes(bytes, 10s);
  ASSERT_TRUE(r2) << r2.message();
  auto d2 = pr::decode(r2->data(), r2->size(), pr::kTransportMaxMessageBytes);
  ASSERT_TRUE(d2);
  EXPECT_FALSE(d2->reply().ok());
  EXPECT_NE(d2->reply().error().find("no request set"), std::string::npos) << d2->reply().error();
  ++bad;
  // The CLI refuses a verb it does not know without bothering the server.
  auto cli = server.ctl({"frobnicate"});
  EXPECT_NE(cli.exit_code, 0);

  // Wait until the stream's rejections are counted (the 100 MB message takes a moment).
  nlohmann::json st;
  for (int i = 0; i < 100; ++i) {
    st = server.stats();
    if (as_u64(st, "messages_rejected") >= static_cast<uint64_t>(bad)) break;
    std::this_thread::sleep_for(100ms);
  }
  EXPECT_EQ(as_u64(st, "messages_rejected"), static_cast<uint64_t>(bad)) << st.dump();
  EXPECT_EQ(as_u64(st, "last_seq"), 10u);  // the last good state is still the one rendered
  // Every rejection is in the ring with its seq and channel; the newest reason per channel.
  ASSERT_EQ(st["rejected"].size(), static_cast<size_t>(bad)) << st.dump();
  bool saw_stale = false;
  for (const auto& r : st["rejected"]) saw_stale |= r["seq"] == 9 && r["channel"] == "state" &&
                                                    r["reason"].get<std::string>().find("stale") != std::string::npos;
  EXPECT_TRUE(saw_stale) << st["rejected"].dump();
  EXPECT_NE(st["last_state_error"].get<std::string>(), "");
  EXPECT_NE(st["last_control_error"].get<std::string>().find("no request set"), std::string::npos);
  EXPECT_GT(as_u64(st, "frames_rendered"), frames_before);  // and the server kept rendering
  auto ping = server.ctl({"ping"});
  EXPECT_EQ(ping.exit_code, 0) << ping.output;
  const std::string log = server.log();
  EXPECT_NE(log.find("rejected state"), std::string::npos) << log;

  // A good state after all that is taken as usual.
  auto after = server.send({"--seq", "20", "--pose", "60,-1.75,0"});
  ASSERT_EQ(after.exit_code, 0);
  EXPECT_EQ(server.ctl({"capture", server.file("b.png").string(), "--min-seq", "20"}).exit_code, 0);
}

TEST(ServerIntegrationTest, CaptureTimesOutWithAReasonAndTheServerGoesOn) {
  START_SERVER(server, "timeout");
  auto cap = server.ctl({"capture", server.file("never.png").string(), "--min-seq", "999", "--timeout", "0.5"});
  EXPECT_EQ(cap.exit_code, 1);
  EXPECT_NE(cap.output.find("no frame from seq >= 999"), std::string::npos) << cap.output;
  EXPECT_FALSE(fs::exists(server.file("never.png")));
  EXPECT_EQ(server.ctl({"ping"}).exit_code, 0);
}

TEST(ServerIntegrationTest, SceneErrorsNameFileAndKeyAndLoadSceneStaysInsideTheAssetRoot) {
  const fs::path assets = fs::path(::testing::TempDir()) / ("roadlux-assets-" + std::to_string(::getpid()));
  fs::create_directories(assets);
  {
    std::ofstream(assets / "bad.json") << R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2},
      "road": {"segments": [{"type": "straight", "length_m": "long"}]}})";
    std::ofstream(assets / "good.json") << R"({"name": "short", "geo_reference": {"lat_deg": 48, "lon_deg": 2},
      "road": {"segments": [{"type": "straight", "length_m": 300}]}})";
  }
  // At start: a clear error and a non-zero exit.
  auto bad_start = run_command({kRoadlux, "serve", "--headless", "--scene", (assets / "bad.json").string(),
                                "--state-bind", "tcp://127.0.0.1:*", "--control", "tcp://127.0.0.1:*"},
                               30s);
  EXPECT_NE(bad_start.exit_code, 0);
  EXPECT_NE(bad_start.output.find("bad.json: road.segments[0].length_m: expected a number"), std::string::npos)
      << bad_start.output;

  ServerProcess server("scenes", {"--assets", assets.string()});
  ASSERT_TRUE(server.ok()) << server.log();
  auto bad = server.ctl({"load-scene", "bad.json"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("road.segments[0].length_m"), std::string::npos) << bad.output;
  auto outside = server.ctl({"load-scene", "../../etc/passwd"});
  EXPECT_EQ(outside.exit_code, 1);
  EXPECT_NE(outside.output.find("outside the asset root"), std::string::npos) << outside.output;
  auto absolute = server.ctl({"load-scene", (assets / "good.json").string()});
  EXPECT_EQ(absolute.exit_code, 1);
  auto good = server.ctl({"load-scene", "good.json"});
  EXPECT_EQ(good.exit_code, 0) << good.output;
  EXPECT_EQ(server.stats().at("scene"), "short");
}

TEST(ServerIntegrationTest, WindowedServerRendersTheSameWayUnderXvfb) {
  // The same renderer in a GLFW window. Here there is no display, so Xvfb provides one.
  const bool have_xvfb = run_command({"/bin/sh", "-c", "command -v xvfb-run"}, 10s).exit_code == 0;
  if (!have_xvfb) {
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true") FAIL() << "CI=true and xvfb-run missing (scripts/setup.sh installs xvfb)";
    GTEST_SKIP() << "xvfb-run not installed";
  }
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-win-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string endpoints = (dir / "endpoints.json").string();
  Process proc({"/usr/bin/xvfb-run", "-a", "-s", "-screen 0 640x480x24", kRoadlux, "serve", "--window", "--size", "320x240",
                "--state-bind", "tcp://127.0.0.1:*", "--control", "tcp://127.0.0.1:*", "--endpoints-file", endpoints},
               (dir / "serve.log").string());
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!fs::exists(endpoints) && proc.running() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(fs::exists(endpoints)) << roadlux::testing::read_text_file((dir / "serve.log").string());
  const auto j = nlohmann::json::parse(roadlux::testing::read_text_file(endpoints));
  const std::string state = j.at("state"), control = j.at("control");
  ASSERT_EQ(run_command({kRoadlux, "send", "--connect", state, "--seq", "4", "--pose", "20,-1.75,0"}, 30s).exit_code, 0);
  const std::string exr = (dir / "w.exr").string();
  auto cap = run_command({kRoadlux, "ctl", "--control", control, "capture", exr, "--min-seq", "4"}, 30s);
  ASSERT_EQ(cap.exit_code, 0) << cap.output;
  auto stats = run_command({kRoadlux, "ctl", "--control", control, "stats"}, 30s);
  EXPECT_NE(stats.output.find("GLFW window"), std::string::npos) << stats.output;
  auto img = roadlux::visual_server::read_image_linear(exr);
  ASSERT_TRUE(img) << img.message();
  EXPECT_GT(roadlux::testing::grey_column(img->rgb, img->width, 122, 135), 0.0);  // the road is there
  EXPECT_EQ(run_command({kRoadlux, "ctl", "--control", control, "shutdown"}, 30s).exit_code, 0);
  EXPECT_EQ(proc.wait(20s), 0);
}

// `kill -TERM` ends the server with exit code 0 every time, also while it sits in zmq::poll
// with --fps 0 (no frame due: the signal interrupts the poll, EINTR, which is retried or ends
// the loop, never aborts it).
TEST(ServerIntegrationTest, SigtermExitsZeroEveryTime) {
  for (int i = 0; i < 6; ++i) {
    ServerProcess server("sigterm" + std::to_string(i), {"--fps", i % 2 ? "0" : "60"});
    ASSERT_TRUE(server.ok()) << server.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(50 + 40 * i));
    ASSERT_EQ(::kill(server.process().pid(), SIGTERM), 0);
    EXPECT_EQ(server.process().wait(20s), 0) << "try " << i << ":\n" << server.log();
  }
}

// stats names every pass with its median time, the active variant bits and the programs
// compiled (the contract of the render-architecture issue).
TEST(ServerIntegrationTest, StatsReportPassesVariantAndPrograms) {
  START_SERVER(server, "passes");
  ASSERT_EQ(server.send({"--seq", "3", "--pose", "50,-1.75,0", "--fog", "300"}).exit_code, 0);
  const auto cap = server.ctl({"capture", server.file("f.png").string(), "--min-seq", "3"});
  ASSERT_EQ(cap.exit_code, 0) << cap.output;
  const auto j = server.stats();
  ASSERT_TRUE(j.contains("passes")) << j.dump();
  for (const char* pass : {"road", "sky", "tonemap"}) {
    ASSERT_TRUE(j["passes"].contains(pass)) << pass << " missing: " << j.dump();
    EXPECT_GE(j["passes"][pass]["gpu_ms"].get<double>(), 0.0);
  }
  const auto variant = j.at("variant").get<std::vector<std::string>>();
  EXPECT_NE(std::find(variant.begin(), variant.end(), "FOG"), variant.end()) << j.dump();
  EXPECT_NE(std::find(variant.begin(), variant.end(), "SKY_AMBIENT"), variant.end());
  ASSERT_GE(j.at("programs").size(), 5u);
  for (const auto& p : j["programs"]) EXPECT_GT(p.at("compile_ms").get<double>(), 0.0) << p.dump();
}

namespace {
// Mean luminance Y over a rectangle of a linear image (fractions of width and height).
double mean_y(const roadlux::visual_server::LinearImage& im, double x0, double x1, double y0, double y1) {
  double s = 0;
  int n = 0;
  for (int y = static_cast<int>(y0 * im.height); y < static_cast<int>(y1 * im.height); ++y)
    for (int x = static_cast<int>(x0 * im.width); x < static_cast<int>(x1 * im.width); ++x, ++n) {
      const float* p = &im.rgb[(static_cast<size_t>(y) * im.width + x) * 3];
      s += 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    }
  return n ? s / n : 0.0;
}
}  // namespace

TEST(ServerIntegrationTest, NightContractHeadlampsTrafficGlareAndUploadedPhotometry) {
  ServerProcess server("night", {"--fps", "0"});
  ASSERT_TRUE(server.ok()) << server.log();
  const std::vector<std::string> night = {"--pose", "0,-1.75,0", "--ypr", "0,0,0", "--sun", "270,-10"};
  auto send = [&](int seq, const std::vector<std::string>& more) { server.send_seq(night, seq, more); };
  auto capture = [&](int seq, const std::string& name) { return server.capture_exr(seq, name); };
  send(2, {"--headlamps", "off"});
  const auto dark = capture(2, "dark.exr");
  send(3, {"--headlamps", "low", "--traffic", "60,1.75,180"});
  const auto lit = capture(3, "lit.exr");
  // The road ahead (lower middle of the frame) is lit by the low beams.
  const double road_dark = mean_y(dark, 0.4, 0.6, 0.7, 0.9), road_lit = mean_y(lit, 0.4, 0.6, 0.7, 0.9);
  EXPECT_GT(road_lit, 20.0 * road_dark + 0.05) << road_lit << " vs " << road_dark;
  // The side file: two oncoming lamps, visible, with their illuminance at the eye.
  const auto side = nlohmann::json::parse(roadlux::testing::read_text_file(server.file("lit.json").string()));
  ASSERT_EQ(side.at("glare_sources").size(), 2u) << side.dump();
  for (const auto& g : side.at("glare_sources")) {
    EXPECT_TRUE(g.at("visible").get<bool>());
    EXPECT_GT(g.at("e_eye_lx").get<double>(), 0.001);
  }
  EXPECT_GT(side.at("veil_at_centre_cd_m2").get<double>(), 0.0);
  const auto stats = server.stats();
  std::vector<std::string> variant = stats.at("variant");
  EXPECT_NE(std::find(variant.begin(), variant.end(), "HEADLAMPS"), variant.end());
  EXPECT_NE(std::find(variant.begin(), variant.end(), "GLARE"), variant.end());

  // upload-photometry: the high beam's photometry for unit 0's low beam lights the far road more.
  // (Without traffic, whose glare would cover the far road.)
  const std::string high = std::string(ROADLUX_LAMPS_DIR) + "/high-beam.ies";
  send(4, {"--headlamps", "low"});
  const auto before = capture(4, "before.exr");
  const auto up = server.ctl({"upload-photometry", "--lamp", "0", high});
  ASSERT_EQ(up.exit_code, 0) << up.output;
  send(5, {"--headlamps", "low"});
  const auto uploaded = capture(5, "uploaded.exr");
  const double far_before = mean_y(before, 0.45, 0.55, 0.52, 0.58), far_after = mean_y(uploaded, 0.45, 0.55, 0.52, 0.58);
  EXPECT_GT(far_after, 1.5 * far_before) << far_after << " vs " << far_before;
  // Traffic vehicles carry the uploaded lamp too.
  const auto traffic_up = server.ctl({"upload-photometry", "--traffic", "--lamp", "1", high});
  ASSERT_EQ(traffic_up.exit_code, 0) << traffic_up.output;
  EXPECT_NE(traffic_up.output.find("traffic unit 1"), std::string::npos) << traffic_up.output;
  // Refused with a reason, and the server goes on: an unknown unit, and a TILT file.
  const auto unknown = server.ctl({"upload-photometry", "--lamp", "9", high});
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_NE(unknown.output.find("lamp_id"), std::string::npos) << unknown.output;
  const fs::path tilt = server.file("tilt.ies");
  {
    std::string text = roadlux::testing::read_text_file(high);
    const size_t t = text.find("TILT=NONE");
    ASSERT_NE(t, std::string::npos);
    text.replace(t, 9, "TILT=/etc/passwd");
    std::ofstream(tilt) << text;
  }
  const auto tilted = server.ctl({"upload-photometry", "--lamp", "0", tilt.string()});
  EXPECT_NE(tilted.exit_code, 0);
  EXPECT_NE(tilted.output.find("TILT"), std::string::npos) << tilted.output;
  EXPECT_EQ(server.ctl({"ping"}).exit_code, 0);
}

// A capture that waits for a frame that will never come holds up nobody: ping, stats and
// shutdown are answered meanwhile (REQ/REP held every request behind it for up to 600 s), and
// the wait is dropped as soon as its client goes.
TEST(ServerIntegrationTest, AWaitingCaptureBlocksNoOtherRequest) {
  START_SERVER(server, "nonblocking");
  zmq::context_t ctx;
  v1::ControlRequest cap;
  cap.mutable_capture()->set_min_seq(uint64_t{1} << 63);
  cap.mutable_capture()->set_timeout_s(600);
  cap.mutable_capture()->set_format(v1::IMAGE_FORMAT_NONE);
  {
    pr::ControlClient waiting(ctx, server.control());
    // The client gives up after 300 ms and closes its socket; the server's wait must go too.
    auto r = waiting.call(cap, 300ms);
    EXPECT_FALSE(r);
  }
  pr::ControlClient holder(ctx, server.control());
  std::thread held([&] { (void)holder.call(cap, 3s); });  // waits on the server all the while
  std::this_thread::sleep_for(200ms);
  for (int i = 0; i < 5; ++i) {
    pr::ControlClient c(ctx, server.control());
    v1::ControlRequest ping;
    ping.mutable_ping();
    auto r = c.call(ping, 2s);
    ASSERT_TRUE(r) << r.message();
    EXPECT_TRUE(r->ok());
  }
  const auto st = server.stats();
  EXPECT_EQ(as_u64(st, "captures_waiting"), 1u) << st.dump();
  EXPECT_EQ(as_u64(st, "captures_dropped"), 1u) << st.dump();  // the client that left
  held.join();
  auto down = server.ctl({"shutdown"});
  EXPECT_EQ(down.exit_code, 0) << down.output;
  EXPECT_EQ(server.process().wait(10s), 0) << server.log();
}

// Seq policy of protocol v1.1: seq 0 and stale seqs are rejected with their reason; set_state
// takes the next seq; reset_sequence lets a restarted sender begin again at 1.
TEST(ServerIntegrationTest, SeqMustIncreaseUntilReset) {
  START_SERVER(server, "seq");
  ASSERT_EQ(server.send({"--seq", "100", "--pose", "30,-1.75,0"}).exit_code, 0);
  ASSERT_EQ(server.ctl({"capture", server.file("a.png").string(), "--min-seq", "100"}).exit_code, 0);
  const fs::path json = server.file("state.json");
  std::ofstream(json) << R"({"ego_pose": {"position": {"x": 50, "y": -1.75}, "orientation": {"w": 1}}})";
  auto set = server.ctl({"set-state", json.string()});
  ASSERT_EQ(set.exit_code, 0) << set.output;
  EXPECT_NE(set.output.find("seq 101"), std::string::npos) << set.output;
  ASSERT_EQ(server.send({"--seq", "7", "--pose", "60,-1.75,0"}).exit_code, 0);  // stale: 7 <= 101
  nlohmann::json st;
  for (int i = 0; i < 50 && as_u64(st = server.stats(), "messages_rejected") < 1; ++i) std::this_thread::sleep_for(50ms);
  EXPECT_NE(st["last_state_error"].get<std::string>().find("seq 7: stale"), std::string::npos) << st.dump();
  EXPECT_EQ(as_u64(st, "last_seq"), 101u);
  auto reset = server.ctl({"reset-seq"});
  ASSERT_EQ(reset.exit_code, 0) << reset.output;
  ASSERT_EQ(server.send({"--seq", "7", "--pose", "60,-1.75,0"}).exit_code, 0);
  auto cap = server.ctl({"capture", server.file("b.png").string(), "--min-seq", "7"});
  ASSERT_EQ(cap.exit_code, 0) << cap.output;
  EXPECT_EQ(as_u64(server.stats(), "last_seq"), 7u);
  // The CLI refuses seq 0 itself; the server refuses it from anyone else.
  EXPECT_NE(server.send({"--seq", "0"}).exit_code, 0);
}

// CURVE (contract of the reliability issue): keygen, a server that admits only the keys in a
// folder, clients that present theirs; without CURVE only loopback endpoints.
TEST(ServerIntegrationTest, CurveAdmitsOnlyTheListedClients) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-curve-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "clients");
  for (const char* name : {"server", "clients/sim", "stranger"}) {
    auto k = run_command({kRoadlux, "keygen", "-o", (dir / name).string()}, 30s);
    ASSERT_EQ(k.exit_code, 0) << k.output;
  }
  EXPECT_EQ(fs::status(dir / "server.key").permissions() & (fs::perms::group_all | fs::perms::others_all), fs::perms::none);
  auto again = run_command({kRoadlux, "keygen", "-o", (dir / "server").string()}, 30s);
  EXPECT_NE(again.exit_code, 0);  // never overwrites a key
  EXPECT_NE(again.output.find("exists"), std::string::npos) << again.output;

  ServerProcess server("curve", {"--curve-key", (dir / "server.key").string(), "--curve-clients", (dir / "clients").string()});
  ASSERT_TRUE(server.ok()) << server.log();
  const std::vector<std::string> sim = {"--curve-key", (dir / "clients/sim.key").string(), "--curve-server",
                                        (dir / "server.pub").string()};
  auto with = [&](std::vector<std::string> keys, std::vector<std::string> verb) {
    keys.insert(keys.end(), verb.begin(), verb.end());
    return server.ctl(keys);
  };
  auto ping = with(sim, {"--timeout", "5", "ping"});
  EXPECT_EQ(ping.exit_code, 0) << ping.output << server.log();
  EXPECT_NE(ping.output.find("CURVE"), std::string::npos) << ping.output;
  auto plain = server.ctl({"--timeout", "1", "ping"});
  EXPECT_EQ(plain.exit_code, 3) << plain.output;  // no reply: the handshake never completes
  auto stranger = with({"--curve-key", (dir / "stranger.key").string(), "--curve-server", (dir / "server.pub").string()},
                       {"--timeout", "1", "ping"});
  EXPECT_EQ(stranger.exit_code, 3) << stranger.output;
  auto half = with({"--curve-key", (dir / "clients/sim.key").string()}, {"ping"});
  EXPECT_NE(half.exit_code, 0);  // both or neither
  // The state stream is under CURVE too.
  std::vector<std::string> send_args = sim;
  send_args.insert(send_args.end(), {"--seq", "3", "--pose", "30,-1.75,0"});
  auto sent = server.send(send_args);
  ASSERT_EQ(sent.exit_code, 0) << sent.output;
  auto cap = with(sim, {"capture", server.file("c.png").string(), "--min-seq", "3"});
  EXPECT_EQ(cap.exit_code, 0) << cap.output;
  auto unauth = server.send({"--seq", "4", "--wait", "1"});
  EXPECT_NE(unauth.exit_code, 0);  // never subscribed to: its handshake is refused

  // Without CURVE a non-loopback endpoint is refused unless --allow-remote says otherwise.
  auto open = run_command({kRoadlux, "serve", "--headless", "--size", "64x48", "--state-bind", "tcp://0.0.0.0:*", "--control",
                           "tcp://127.0.0.1:*"}, 30s);
  EXPECT_EQ(open.exit_code, 2);
  EXPECT_NE(open.output.find("not a loopback address"), std::string::npos) << open.output;
}

// Recording and replay (issue 12): a server's tap recorded to .rlxr while states and a
// rendering change arrive; `scenario info` reads it; replaying it twice into a fresh server,
// with a capture at every state, gives byte-identical EXR files; a torn copy is reported and
// repaired without losing the records before the tear.
TEST(ServerIntegrationTest, RecordReplayIsDeterministicAndTornTailsAreMended) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-rec-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path rec = dir / "drive.rlxr";
  {
    ServerProcess live("rec-live", {"--tap", "tcp://127.0.0.1:*", "--fps", "0"});
    ASSERT_TRUE(live.ok()) << live.log();
    const auto eps = nlohmann::json::parse(roadlux::testing::read_text_file(live.file("endpoints.json").string()));
    const std::string tap = eps.at("tap");
    ASSERT_FALSE(tap.empty());
    Process recorder({kRoadlux, "record", "--connect", tap, "-o", rec.string(), "--duration", "6", "--quiet"},
                     (dir / "record.log").string());
    std::this_thread::sleep_for(1s);  // the recorder's subscription reaches the tap
    auto sent = live.send({"--seq", "1", "--count", "12", "--rate", "20", "--pose", "10,-1.75,0", "--sun", "200,20"});
    ASSERT_EQ(sent.exit_code, 0) << sent.output;
    auto night = live.send({"--seq", "50", "--sim-time", "2", "--pose", "40,-1.75,0", "--sun", "270,-10", "--headlamps", "low", "--traffic", "90,1.75,180"});
    ASSERT_EQ(night.exit_code, 0) << night.output;
    ASSERT_EQ(recorder.wait(20s), 0) << roadlux::testing::read_text_file((dir / "record.log").string());
  }
  auto info = run_command({kRoadlux, "scenario", "info", rec.string(), "--json"}, 30s);
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const auto j = nlohmann::json::parse(info.output);
  EXPECT_EQ(j["states"], 13) << info.output;
  EXPECT_EQ(j["first_seq"], 1);
  EXPECT_EQ(j["last_seq"], 50);
  EXPECT_EQ(j["crc_ok"], true);
  EXPECT_EQ(j["torn_tail"], false);
  EXPECT_GT(j["duration_s"].get<double>(), 0.0);

  std::vector<std::string> runs;
  for (int run = 0; run < 2; ++run) {
    ServerProcess fresh("rec-replay" + std::to_string(run), {"--fps", "0"});
    ASSERT_TRUE(fresh.ok()) << fresh.log();
    const fs::path frames = dir / ("frames" + std::to_string(run));
    auto r = run_command({kRoadlux, "replay", rec.string(), "--connect", fresh.state(), "--control", fresh.control(), "--speed", "0",
                          "--capture", frames.string(), "--quiet"}, 120s);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("13 states"), std::string::npos) << r.output;
    std::string all;
    for (int i = 1; i <= 13; ++i) {
      const fs::path f = frames / fmt::format("frame_{:06d}.exr", i);
      ASSERT_TRUE(fs::exists(f)) << f;
      all += roadlux::testing::read_text_file(f.string());
    }
    runs.push_back(all);
  }
  EXPECT_EQ(runs[0].size(), runs[1].size());
  EXPECT_TRUE(runs[0] == runs[1]) << "the two replays rendered different frames";
  // The first and last frames differ (day, then night): the capture followed the replay.
  EXPECT_NE(roadlux::testing::read_text_file((dir / "frames0/frame_000001.exr").string()),
            roadlux::testing::read_text_file((dir / "frames0/frame_000013.exr").string()));

  // A torn copy: reported with offset and record number, readable, then repaired.
  const std::string whole = roadlux::testing::read_text_file(rec.string());
  const fs::path torn = dir / "torn.rlxr";
  std::ofstream(torn, std::ios::binary) << whole.substr(0, whole.size() - 9);
  auto tinfo = run_command({kRoadlux, "scenario", "info", torn.string(), "--json"}, 30s);
  EXPECT_EQ(tinfo.exit_code, 1) << tinfo.output;  // readable, not whole
  const auto tj = nlohmann::json::parse(tinfo.output.substr(0, tinfo.output.rfind('}') + 1));
  EXPECT_EQ(tj["torn_tail"], true);
  EXPECT_EQ(tj["records"].get<int>(), j["records"].get<int>() - 1);
  EXPECT_EQ(tj["tail"]["record"].get<int>(), j["records"].get<int>() - 1);
  auto fix = run_command({kRoadlux, "scenario", "repair", torn.string()}, 30s);
  EXPECT_EQ(fix.exit_code, 0) << fix.output;
  auto again = run_command({kRoadlux, "scenario", "info", torn.string(), "--json"}, 30s);
  EXPECT_EQ(again.exit_code, 0) << again.output;
}

// replay --step: one state per line on stdin; the end of input ends the replay.
TEST(ServerIntegrationTest, ReplayStepAdvancesOneStatePerLine) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-step-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path rec = dir / "five.rlxr";
  {
    auto w = roadlux::scenarios::RecordingWriter::create(rec.string(), {});
    ASSERT_TRUE(w) << w.message();
    for (uint64_t i = 1; i <= 5; ++i) {
      v1::Envelope e = pr::make_envelope(i, 0.1 * static_cast<double>(i));
      pr::set_pose({10.0 * static_cast<double>(i), -1.75, 0}, {}, e.mutable_state()->mutable_ego_pose());
      ASSERT_TRUE((*w)->append(e.sim_time_s(), pr::encode(e)));
    }
  }
  START_SERVER(server, "step");
  const std::string cmd = fmt::format("printf 'a\\nb\\n' | {} replay {} --connect {} --control {} --step", kRoadlux, rec.string(),
                                      server.state(), server.control());
  auto r = run_command({"/bin/sh", "-c", cmd}, 60s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 states"), std::string::npos) << r.output;
  auto cap = server.ctl({"capture", server.file("s.png").string(), "--min-seq", "2"});
  EXPECT_EQ(cap.exit_code, 0) << cap.output;
  EXPECT_EQ(as_u64(server.stats(), "last_seq"), 2u);
}

// scenario import: the shipped OSI trace into a recording, replayed frame by frame into a
// fresh server (every state accepted, one capture each); a torn trace keeps what precedes the
// fault and exits 1; a foreign file exits 2 and writes nothing.
TEST(ServerIntegrationTest, ImportedOsiTraceReplaysIntoAServer) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-import-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string trace = std::string(ROADLUX_TEST_DATA) + "/osi/20261213T000000Z_sv_380_6302_60_night-oncoming.osi";
  const fs::path rec = dir / "night.rlxr";
  auto imp = run_command({kRoadlux, "scenario", "import", "--osi", trace, "-o", rec.string(), "--quiet"}, 60s);
  ASSERT_EQ(imp.exit_code, 0) << imp.output;
  auto info = run_command({kRoadlux, "scenario", "info", rec.string(), "--json"}, 30s);
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const auto j = nlohmann::json::parse(info.output);
  EXPECT_EQ(j["states"], 60);
  EXPECT_EQ(j["first_seq"], 1);
  EXPECT_EQ(j["last_seq"], 60);
  EXPECT_NEAR(j["duration_s"].get<double>(), 2.95, 1e-9);

  ServerProcess server("import-replay", {"--fps", "0"});
  ASSERT_TRUE(server.ok()) << server.log();
  const fs::path frames = dir / "frames";
  auto r = run_command({kRoadlux, "replay", rec.string(), "--connect", server.state(), "--control", server.control(), "--speed", "0",
                        "--to", "10.2", "--capture", frames.string(), "--quiet"}, 120s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (int i = 1; i <= 5; ++i) EXPECT_TRUE(fs::exists(frames / fmt::format("frame_{:06d}.exr", i))) << i;
  auto stats = server.ctl({"stats"});
  ASSERT_EQ(stats.exit_code, 0) << stats.output;
  const auto s = nlohmann::json::parse(stats.output);
  EXPECT_EQ(s["messages_rejected"], 0) << stats.output;
  EXPECT_TRUE(s["rejected"].empty()) << stats.output;
  EXPECT_EQ(s["last_seq"], 5) << stats.output;

  const std::string whole = roadlux::testing::read_text_file(trace);
  const fs::path torn = dir / "20261213T000000Z_sv_380_6302_60_torn.osi";
  std::ofstream(torn, std::ios::binary) << whole.substr(0, whole.size() - 100);
  const fs::path torn_rec = dir / "torn.rlxr";
  auto t = run_command({kRoadlux, "scenario", "import", "--osi", torn.string(), "-o", torn_rec.string(), "--json", "--quiet"}, 60s);
  EXPECT_EQ(t.exit_code, 1) << t.output;
  EXPECT_NE(t.output.find("torn tail"), std::string::npos) << t.output;
  auto tinfo = run_command({kRoadlux, "scenario", "info", torn_rec.string(), "--json"}, 30s);
  ASSERT_EQ(tinfo.exit_code, 0) << tinfo.output;
  EXPECT_EQ(nlohmann::json::parse(tinfo.output)["states"], 59);

  const fs::path foreign = dir / "notes_sv_.osi";
  std::ofstream(foreign, std::ios::binary) << "\xff\xff\xff\x7f not a trace";
  const fs::path none = dir / "none.rlxr";
  auto f = run_command({kRoadlux, "scenario", "import", "--osi", foreign.string(), "-o", none.string()}, 60s);
  EXPECT_EQ(f.exit_code, 2) << f.output;
  EXPECT_NE(f.output.find("not an OSI trace"), std::string::npos) << f.output;
  EXPECT_FALSE(fs::exists(none));
}

// Protocol v1.2: a state picks one of the scene's ego lamp sets; the same pose lit by set A and
// by set B renders differently; an unknown tag is refused with the tags there are; the tap's
// recording keeps which set each state asked for.
TEST(ServerIntegrationTest, LampSetSwitchesPerStateAndTheRecordingKeepsIt) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-sets-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string scene = std::string(ROADLUX_SCENES_DIR) + "/night-country-road.json";
  ServerProcess server("lamp-sets", {"--scene", scene, "--tap", "tcp://127.0.0.1:*", "--fps", "0"});
  ASSERT_TRUE(server.ok()) << server.log();
  const auto eps = nlohmann::json::parse(roadlux::testing::read_text_file(server.file("endpoints.json").string()));
  const fs::path rec = dir / "sets.rlxr";
  Process recorder({kRoadlux, "record", "--connect", eps.at("tap"), "-o", rec.string(), "--duration", "5", "--quiet"},
                   (dir / "record.log").string());
  std::this_thread::sleep_for(1s);
  std::vector<std::string> frames;
  int seq = 1;
  for (const char* set : {"A", "B"}) {
    auto sent = server.send({"--seq", std::to_string(seq), "--pose", "50,-1.75,0", "--sun", "0,-20", "--headlamps", "low", "--lamp-set", set});
    ASSERT_EQ(sent.exit_code, 0) << sent.output;
    const fs::path exr = dir / fmt::format("{}.exr", set);
    auto cap = server.ctl({"capture", exr.string(), "--min-seq", std::to_string(seq), "--timeout", "20"});
    ASSERT_EQ(cap.exit_code, 0) << cap.output;
    frames.push_back(roadlux::testing::read_text_file(exr.string()));
    EXPECT_EQ(server.stats()["ego_lamp_set"], set);
    ++seq;
  }
  EXPECT_NE(frames[0], frames[1]) << "set B lit the road exactly as set A";
  auto bad = server.send({"--seq", "9", "--pose", "50,-1.75,0", "--headlamps", "low", "--lamp-set", "C"});
  ASSERT_EQ(bad.exit_code, 0) << bad.output;  // send does not know the scene's sets; the server does
  std::this_thread::sleep_for(500ms);
  const auto st = server.stats();
  EXPECT_NE(st["last_state_error"].get<std::string>().find("\"C\" is not one of the scene's lamps.ego_sets (\"A\", \"B\")"),
            std::string::npos) << st.dump();
  EXPECT_EQ(st["ego_lamp_set"], "B");  // the last good state stays
  ASSERT_EQ(recorder.wait(20s), 0) << roadlux::testing::read_text_file((dir / "record.log").string());
  auto scan = roadlux::scenarios::read_recording(rec.string(), true);
  ASSERT_TRUE(scan) << scan.message();
  std::vector<std::string> recorded;
  for (const auto& r : scan->records) {
    auto env = roadlux::protocol::decode(r.bytes.data(), r.bytes.size(), roadlux::scenarios::kMaxRecordBytes);
    ASSERT_TRUE(env) << env.message();
    if (env->has_state()) recorded.push_back(env->state().ego_lamp_set());
  }
  EXPECT_EQ(recorded, (std::vector<std::string>{"A", "B"}));
}

// The shipped drives: each is what `scenario drive` makes of its spec today (so a spec change
// without a regenerated recording fails here), and replays into the night scene with every
// state accepted.
TEST(ServerIntegrationTest, ShippedDrivesAreCurrentAndReplayCleanly) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-drives-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path drives = fs::path(ROADLUX_SCENES_DIR).parent_path() / "drives";
  ServerProcess server("drives", {"--scene", std::string(ROADLUX_SCENES_DIR) + "/night-country-road.json", "--fps", "0"});
  ASSERT_TRUE(server.ok()) << server.log();
  for (const char* name : {"night-country-road", "wet-dusk", "fog-bank"}) {
    const fs::path shipped = drives / (std::string(name) + ".rlxr");
    const fs::path fresh = dir / (std::string(name) + ".rlxr");
    auto made = run_command({kRoadlux, "scenario", "drive", (drives / (std::string(name) + ".json")).string(), "-o", fresh.string()}, 60s);
    ASSERT_EQ(made.exit_code, 0) << made.output;
    auto a = roadlux::scenarios::read_recording(shipped.string(), true);
    auto b = roadlux::scenarios::read_recording(fresh.string(), true);
    ASSERT_TRUE(a && b) << a.message() << b.message();
    ASSERT_EQ(a->records.size(), b->records.size()) << name << ": regenerate with scripts/make_drives.sh";
    for (size_t i = 0; i < a->records.size(); ++i)
      ASSERT_EQ(a->records[i].bytes, b->records[i].bytes) << name << " record " << i << ": regenerate with scripts/make_drives.sh";
    auto r = run_command({kRoadlux, "replay", shipped.string(), "--connect", server.state(), "--control", server.control(), "--speed", "0",
                          "--to", "1.5", "--quiet"}, 120s);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto st = server.stats();
    EXPECT_EQ(st["messages_rejected"], 0) << name << ": " << st.dump();
  }
}

// The BTF road contract (issue: BTF road in the server): the shipped BTF scene, a dry day frame
// and a wet one differ on the road; stats name the BTF bits and what is in GPU memory, and a dry
// frame never uploads the wet BTF.
TEST(ServerIntegrationTest, BtfRoadDryWetAndBlendedThroughTheContract) {
  ServerProcess server("btf", {"--fps", "0", "--scene", std::string(ROADLUX_SCENES_DIR) + "/btf-country-road.json"});
  ASSERT_TRUE(server.ok()) << server.log();
  const std::vector<std::string> day = {"--pose", "20,-1.75,0", "--ypr", "0,0,0", "--sun", "200,35"};
  auto send = [&](int seq, const std::vector<std::string>& more) { server.send_seq(day, seq, more); };
  auto capture = [&](int seq, const std::string& name) { return server.capture_exr(seq, name); };
  auto strings = [](const nlohmann::json& j, const char* key) {
    return j.contains(key) ? j.at(key).get<std::vector<std::string>>() : std::vector<std::string>{};
  };
  auto has = [](const std::vector<std::string>& v, const std::string& what) {
    return std::any_of(v.begin(), v.end(), [&](const std::string& s) { return s.find(what) != std::string::npos; });
  };
  send(1, {});
  const auto dry = capture(1, "dry.exr");
  auto stats = server.stats();
  EXPECT_TRUE(has(strings(stats, "variant"), "BTF"));
  EXPECT_FALSE(has(strings(stats, "variant"), "BTF_WET"));
  EXPECT_TRUE(has(strings(stats, "materials_uploaded"), "asphalt: dry")) << stats.dump();
  EXPECT_FALSE(has(strings(stats, "materials_uploaded"), "wet")) << "a dry frame uploads no wet BTF: " << stats.dump();
  // The shipped markings are the PCA marking paint, drawn factored like the asphalt.
  bool markings_factored = false;
  for (const std::string& line : strings(stats, "materials_uploaded"))
    markings_factored = markings_factored || (line.rfind("marking: dry roadlux:materials/marking-paint-pca.btfc", 0) == 0 && line.find("factored") != std::string::npos);
  EXPECT_TRUE(markings_factored) << stats.dump();
  send(2, {"--wet", "--film-mm", "2"});
  const auto wet = capture(2, "wet.exr");
  stats = server.stats();
  EXPECT_TRUE(has(strings(stats, "variant"), "BTF_WET"));
  EXPECT_FALSE(has(strings(stats, "variant"), "BTF_BLEND")) << "a 2 mm film is past full_wet_film_mm: the wet BTF alone";
  EXPECT_TRUE(has(strings(stats, "materials_uploaded"), "asphalt: wet")) << stats.dump();
  // The shipped wet asphalt is PCA too, drawn factored, with its water layer per pixel.
  EXPECT_TRUE(has(strings(stats, "variant"), "BTF_WET_FACTORED")) << stats.dump();
  bool wet_factored = false;
  for (const std::string& line : strings(stats, "materials_uploaded"))
    wet_factored = wet_factored || (line.rfind("asphalt: wet roadlux:materials/asphalt-wet-pca.btfc", 0) == 0 && line.find("factored") != std::string::npos);
  EXPECT_TRUE(wet_factored) << stats.dump();
  // The road (lower middle) differs; the sky (top) does not.
  const double road_dry = mean_y(dry, 0.3, 0.7, 0.75, 0.95), road_wet = mean_y(wet, 0.3, 0.7, 0.75, 0.95);
  EXPECT_GT(std::abs(road_wet - road_dry), 0.05 * road_dry) << road_wet << " vs " << road_dry;
  EXPECT_NEAR(mean_y(wet, 0.3, 0.7, 0.05, 0.2), mean_y(dry, 0.3, 0.7, 0.05, 0.2), 1e-3 * mean_y(dry, 0.3, 0.7, 0.05, 0.2));
  send(3, {"--wet", "--film-mm", "0.3"});
  capture(3, "blend.exr");
  EXPECT_TRUE(has(strings(server.stats(), "variant"), "BTF_BLEND"));
}

// The contract of `roadlux bench long-road --json`: on a 150 km road at 160 x 128 most tiles in
// the frustum fall under a pixel and are left out, the tiles drawn and left out add up to every
// tile in view, and leaving them out changes at most one pixel each (measured: 2 831 of 2 878
// left out, no pixel changed). A length past the scene format's vertex bound is refused with
// the bound named.
TEST(ServerIntegrationTest, BenchLongRoadLeavesOutTheTilesUnderAPixel) {
  auto r = run_command({kRoadlux, "bench", "long-road", "--size", "160x128", "--frames", "1", "--km", "50", "--json"}, 120s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const size_t brace = r.output.find('{');
  ASSERT_NE(brace, std::string::npos) << r.output;
  const auto j = nlohmann::json::parse(r.output.substr(brace));
  const auto every = j.at("every_tile"), less = j.at("subpixel_left_out");
  EXPECT_EQ(every.at("tiles_subpixel").get<size_t>(), 0u);
  const size_t in_view = every.at("tiles_drawn").get<size_t>(), left_out = less.at("tiles_subpixel").get<size_t>();
  EXPECT_EQ(less.at("tiles_drawn").get<size_t>() + left_out, in_view);
  EXPECT_GT(left_out, in_view / 2);
  EXPECT_LE(j.at("pixels_changed").get<size_t>(), left_out);
  EXPECT_EQ(j.at("road_km").get<double>(), 150.0);
  for (const char* k : {"shipped", "every_tile", "subpixel_left_out"}) EXPECT_GT(j.at(k).at("median_ms").get<double>(), 0.0) << k;

  auto too_long = run_command({kRoadlux, "bench", "long-road", "--km", "1000"}, 60s);
  EXPECT_EQ(too_long.exit_code, 2) << too_long.output;
  EXPECT_NE(too_long.output.find("road vertices"), std::string::npos) << too_long.output;
}

// bench frame --night --scene: the night of a BTF scene draws its road's sets (the night's wet
// road with a 0.5 mm film: dry and wet blended, both factored), and says so; the built-in road
// draws Phong; a scene that does not exist is refused before any rendering.
TEST(ServerIntegrationTest, BenchFrameNightDrawsTheBtfSetsOfTheSceneItIsGiven) {
  auto drawn = [](const std::string& output) {
    const size_t brace = output.find('{');
    EXPECT_NE(brace, std::string::npos) << output;
    std::vector<std::string> names;
    if (brace == std::string::npos) return names;
    const auto j = nlohmann::json::parse(output.substr(brace));
    EXPECT_GT(j.at("night").at("median_ms").get<double>(), 0.0);
    return j.at("night").at("variant_drawn").get<std::vector<std::string>>();
  };
  auto has = [](const std::vector<std::string>& v, const char* name) { return std::find(v.begin(), v.end(), name) != v.end(); };
  auto btf = run_command({kRoadlux, "bench", "frame", "--night", "--size", "160x128", "--frames", "1", "--scene",
                          std::string(ROADLUX_SCENES_DIR) + "/btf-country-road.json", "--json"},
                         180s);
  ASSERT_EQ(btf.exit_code, 0) << btf.output;
  const auto b = drawn(btf.output);
  for (const char* bit : {"HEADLAMPS", "FOG", "GLARE", "BTF_BLEND", "BTF_FACTORED", "BTF_WET_FACTORED"}) EXPECT_TRUE(has(b, bit)) << bit;
  // --dry: the dry sets alone, no wet set uploaded or drawn.
  auto dry = run_command({kRoadlux, "bench", "frame", "--night", "--dry", "--size", "160x128", "--frames", "1", "--scene",
                          std::string(ROADLUX_SCENES_DIR) + "/btf-country-road.json", "--json"},
                         180s);
  ASSERT_EQ(dry.exit_code, 0) << dry.output;
  const auto d = drawn(dry.output);
  for (const char* bit : {"HEADLAMPS", "FOG", "BTF", "BTF_FACTORED"}) EXPECT_TRUE(has(d, bit)) << bit;
  for (const char* bit : {"BTF_WET", "BTF_BLEND", "BTF_WET_FACTORED"}) EXPECT_FALSE(has(d, bit)) << bit;
  EXPECT_NE(dry.output.find("\"road\":\"dry\""), std::string::npos) << dry.output;
  EXPECT_NE(run_command({kRoadlux, "bench", "frame", "--dry"}, 30s).exit_code, 0);  // --dry needs --night
  auto phong = run_command({kRoadlux, "bench", "frame", "--night", "--size", "160x128", "--frames", "1", "--json"}, 180s);
  ASSERT_EQ(phong.exit_code, 0) << phong.output;
  const auto p = drawn(phong.output);
  EXPECT_TRUE(has(p, "HEADLAMPS"));
  EXPECT_FALSE(has(p, "BTF"));
  // The march it drew: 128 rows (the frame's), texels four times as wide (Renderer::default_airlight_target).
  const auto j = nlohmann::json::parse(phong.output.substr(phong.output.find('{')));
  EXPECT_EQ(j["night"]["airlight_march"]["target"], nlohmann::json::array({40, 128})) << phong.output;
  EXPECT_EQ(j["night"]["airlight_march"]["samples"].get<int>(), 40);
  auto missing = run_command({kRoadlux, "bench", "frame", "--night", "--scene", "/nonexistent/scene.json"}, 30s);
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.output.find("scene.json"), std::string::npos) << missing.output;
}
