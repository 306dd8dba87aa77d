// roadlux bench: end-to-end measurements that print their figures (never timed tests).
//   codec    messages decoded and validated per second (against a bare protobuf parse)
//   latency  send -> captured frame that reflects it, median and p99
//   frame    frame time of the baseline renderer (and what leaving fog out saves)

#include <algorithm>

#include <Eigen/Dense>
#include <array>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <thread>

#include <unistd.h>
#include <chrono>
#include <cmath>
#include <numeric>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/synth.hpp"
#include "roadlux/headlamps/assessment.hpp"
#include "roadlux/headlamps/generate.hpp"
#include "roadlux/headlamps/photometry_io.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/visual_server/cli.hpp"
#include "roadlux/visual_server/gl_context.hpp"
#include "roadlux/visual_server/in_process_server.hpp"
#include "roadlux/visual_server/renderer.hpp"

namespace roadlux::visual_server {
namespace {

using Clock = std::chrono::steady_clock;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double idx = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(idx)), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (idx - lo);
}

v1::Envelope typical_state(uint64_t seq) {
  v1::Envelope env = protocol::make_envelope(seq, seq / 60.0);
  auto* s = env.mutable_state();
  protocol::set_pose({100.0 + seq, 2.0, 0.0}, {0.1, 0.0, 0.0}, s->mutable_ego_pose());
  s->mutable_sun()->mutable_direction()->set_azimuth_rad(3.0);
  s->mutable_sun()->mutable_direction()->set_elevation_rad(0.5);
  s->mutable_weather()->set_road_surface(v1::ROAD_SURFACE_DRY);
  for (uint32_t id : {0u, 1u}) {
    auto* l = s->add_headlamps();
    l->set_id(id);
    l->set_on(true);
    l->set_beam(v1::BEAM_LOW);
    l->set_dimming(1.0);
  }
  for (uint32_t i = 0; i < 8; ++i) {
    auto* t = s->add_traffic();
    t->set_id(i);
    protocol::set_pose({200.0 + 20 * i, -2.0, 0.0}, {3.1, 0, 0}, t->mutable_pose());
    t->set_lamps_on(true);
  }
  return env;
}

int bench_codec(int n, bool json) {
  const std::string bytes = protocol::encode(typical_state(42));
  protocol::ValidationContext ctx;
  // Baseline: a bare protobuf parse of the same bytes.
  auto t0 = Clock::now();
  size_t sink = 0;
  for (int i = 0; i < n; ++i) {
    v1::Envelope e;
    sink += e.ParseFromString(bytes) ? e.state().traffic_size() : 0;
  }
  const double parse_s = std::chrono::duration<double>(Clock::now() - t0).count();
  t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    auto d = protocol::decode(bytes.data(), bytes.size(), protocol::kMaxStateMessageBytes);
    sink += d ? protocol::validate_envelope(*d.envelope, ctx).size() : 1;
  }
  const double full_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double rate = n / full_s, parse_rate = n / parse_s;
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"message_bytes", bytes.size()}, {"decode_validate_per_s", rate},
                                      {"parse_only_per_s", parse_rate}, {"ratio_to_parse", parse_s / full_s}}
                           .dump());
  } else {
    fmt::print("codec: {}-byte state (2 lamps, 8 traffic vehicles), {} messages\n", bytes.size(), n);
    fmt::print("  decode + validate: {:.0f} msg/s ({:.2f} us each)\n", rate, 1e6 / rate);
    fmt::print("  protobuf parse only (baseline): {:.0f} msg/s; validation costs {:.0f} % on top\n", parse_rate,
               100.0 * (full_s / parse_s - 1.0));
  }
  return sink == 0xffffffff ? 1 : 0;
}

int bench_latency(int w, int h, int poses, double fps, bool png, bool json) {
  ServerConfig cfg;
  cfg.width = w;
  cfg.height = h;
  cfg.fps = fps;
  cfg.quiet = true;
  InProcessServer server(cfg);
  if (!server.ok()) {
    fmt::print(stderr, "roadlux bench: {}\n", server.error());
    return 3;
  }
  zmq::context_t ctx;
  protocol::StatePublisher pub(ctx, server.endpoints().state);
  protocol::ControlClient control(ctx, server.endpoints().control);
  if (!pub.wait_for_subscriber(std::chrono::seconds(10))) return 3;
  std::vector<double> ms;
  for (int i = 1; i <= poses + 5; ++i) {
    const auto t0 = Clock::now();
    pub.publish(typical_state(static_cast<uint64_t>(i)));
    v1::ControlRequest req;
    req.mutable_capture()->set_min_seq(static_cast<uint64_t>(i));
    req.mutable_capture()->set_timeout_s(30);
    req.mutable_capture()->set_format(png ? v1::IMAGE_FORMAT_PNG : v1::IMAGE_FORMAT_NONE);
    std::string err;
    auto r = control.call(req, std::chrono::seconds(35), &err);
    if (!r || !r->ok() || r->capture().seq() < static_cast<uint64_t>(i)) {
      fmt::print(stderr, "roadlux bench: capture {} failed: {}\n", i, r ? r->error() : err);
      return 4;
    }
    if (i > 5) ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());  // 5 warm-up
  }
  const double med = percentile(ms, 0.5), p99 = percentile(ms, 0.99);
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"width", w}, {"height", h}, {"fps", fps}, {"png", png}, {"poses", poses},
                                      {"median_ms", med}, {"p99_ms", p99}, {"max_ms", percentile(ms, 1.0)}}
                           .dump());
  } else {
    fmt::print("latency send -> captured frame, {}x{}, server {} , {} poses, {}:\n", w, h,
               fps > 0 ? fmt::format("paced at {} fps", fps) : std::string("rendering on arrival"), poses,
               png ? "PNG encoded and returned" : "frame metadata only");
    fmt::print("  median {:.2f} ms, p99 {:.2f} ms, max {:.2f} ms\n", med, p99, percentile(ms, 1.0));
  }
  return 0;
}

int bench_frame(int w, int h, int frames, bool json) {
  std::string err;
  auto gl = create_headless_context(w, h, &err);
  if (!gl) {
    fmt::print(stderr, "roadlux bench: {}\n", err);
    return 3;
  }
  auto renderer = Renderer::create(w, h, builtin_scene(), &err);
  if (!renderer) {
    fmt::print(stderr, "roadlux bench: {}\n", err);
    return 3;
  }
  View view;
  view.world_from_vehicle = glm::dmat4(1.0);
  view.world_from_vehicle[3] = glm::dvec4(50.0, -1.75, 0.0, 1.0);
  Lighting clear;
  clear.daylight = clear_sky_daylight({3.0, 0.6});
  // With visibility given as very large, the fog code runs but changes almost nothing: the
  // difference to `clear` is what compiling fog out saves.
  Lighting fog_far = clear;
  fog_far.fog_visibility_m = 1e6;
  auto run = [&](const Lighting& l) {
    for (int i = 0; i < 3; ++i) renderer->render(view, l, true);  // warm-up
    std::vector<double> ms;
    for (int i = 0; i < frames; ++i) ms.push_back(renderer->render(view, l, true).cpu_ms);
    return ms;
  };
  // Interleave the two variants in rounds so that machine noise hits both alike.
  std::vector<double> base, fog;
  for (int round = 0; round < 3; ++round) {
    auto a = run(clear), b = run(fog_far);
    base.insert(base.end(), a.begin(), a.end());
    fog.insert(fog.end(), b.begin(), b.end());
  }
  const double mb = percentile(base, 0.5), mf = percentile(fog, 0.5);
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"width", w}, {"height", h}, {"frames", base.size()}, {"renderer", gl->description()},
                                      {"baseline_median_ms", mb}, {"baseline_p99_ms", percentile(base, 0.99)},
                                      {"with_fog_code_median_ms", mf}, {"fog_code_cost_ratio", mf / mb},
                                      {"road_vertices", renderer->road_vertex_count()}}
                           .dump());
  } else {
    fmt::print("frame time, {}x{}, {} frames each, {}:\n", w, h, base.size(), gl->description());
    fmt::print("  baseline (Lambert + Blinn-Phong, sky, no fog code): median {:.2f} ms, p99 {:.2f} ms ({:.1f} fps)\n", mb,
               percentile(base, 0.99), 1000.0 / mb);
    fmt::print("  same frame with the fog code compiled in (V = 1000 km): median {:.2f} ms, ratio {:.3f}\n", mf, mf / mb);
  }
  return 0;
}

int bench_lamp(bool json) {
  using namespace roadlux::headlamps;
  // A ~1 MB Type A file: the generated low beam resampled on a 0.25 deg grid.
  const Photometry base = generate_low_beam();
  Photometry big = base;
  big.horizontal_deg.clear();
  big.vertical_deg.clear();
  for (int i = 0; i <= 720; ++i) big.horizontal_deg.push_back(-90.0 + 0.25 * i);
  for (int j = 0; j <= 320; ++j) big.vertical_deg.push_back(-40.0 + 0.25 * j);
  big.candela.clear();
  for (double h : big.horizontal_deg)
    for (double v : big.vertical_deg) big.candela.push_back(std::round(base.intensity_at_angles(h, v) * 10) / 10);
  const std::string text = write_ies(big);
  // Baseline: split the same bytes into numbers with from_chars, no structure.
  auto t0 = Clock::now();
  const int reps = 10;
  double sink = 0;
  for (int r = 0; r < reps; ++r) {
    const char* p = text.data();
    const char* end = p + text.size();
    while (p < end) {
      while (p < end && (*p == ' ' || *p == '\n' || *p == '\r')) ++p;
      double v = 0;
      auto res = std::from_chars(p, end, v);
      if (res.ec == std::errc()) sink += v, p = res.ptr;
      else while (p < end && *p != '\n') ++p;
    }
  }
  const double tokenize_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / reps;
  t0 = Clock::now();
  size_t values = 0;
  for (int r = 0; r < reps; ++r) {
    PhotometryError e;
    auto p = parse_ies(text, "bench.ies", &e);
    if (!p) {
      fmt::print(stderr, "roadlux bench lamp: {}\n", e.message);
      return 4;
    }
    values = p->candela.size();
  }
  const double parse_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / reps;

  // Isolux grid of 500 x 500 points, two low-beam lamps; baseline: the same number of bare
  // intensity lookups at fixed angles (no geometry, no cosine).
  LampSet set;
  for (double y : {0.65, -0.65}) {
    MountedLamp l;
    l.photometry = std::make_shared<const Photometry>(base);
    l.position_m = {3.7, y, 0.65};
    set.lamps.push_back(l);
  }
  t0 = Clock::now();
  const IsoluxGrid g = isolux_grid(set, BeamRole::kLow, 0, 120, -20, 20, 500, 500);
  const double grid_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  t0 = Clock::now();
  for (int k = 0; k < 500 * 500 * 2; ++k) sink += base.intensity_at_angles(-20.0 + 40.0 * (k % 997) / 997.0, -5.0 + (k % 89) * 0.1);
  const double lookup_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"file_bytes", text.size()}, {"candela_values", values}, {"parse_ms", parse_ms},
                                      {"tokenize_only_ms", tokenize_ms}, {"parse_mb_per_s", text.size() / 1e3 / parse_ms},
                                      {"isolux_500x500_two_lamps_ms", grid_ms}, {"bare_lookups_ms", lookup_ms},
                                      {"grid_max_lx", *std::max_element(g.lx.begin(), g.lx.end())}}
                           .dump());
  } else {
    fmt::print("lamp: IES parse of a {:.2f} MB Type A file ({} candela values): {:.1f} ms ({:.0f} MB/s)\n",
               text.size() / 1e6, values, parse_ms, text.size() / 1e3 / parse_ms);
    fmt::print("  baseline, splitting the same bytes into numbers only: {:.1f} ms (parse/baseline {:.2f})\n", tokenize_ms,
               parse_ms / tokenize_ms);
    fmt::print("  isolux grid 500 x 500 points, two lamps: {:.1f} ms ({:.0f} ns a point and lamp)\n", grid_ms,
               grid_ms * 1e6 / (500.0 * 500.0 * 2));
    fmt::print("  baseline, 500 x 500 x 2 bare intensity lookups: {:.1f} ms (grid/baseline {:.2f})\n", lookup_ms,
               grid_ms / lookup_ms);
  }
  return sink == -1.0 ? 1 : 0;
}

// One `roadlux btf synth` in a child process, so that its peak memory is its own.
struct SynthRun {
  int size, spp, bounces;
  double seconds = 0, mrays = 0, peak_mb = 0;
  bool ok = false;
};

SynthRun synth_child(const std::string& material, int size, int spp, int bounces, const std::string& dir) {
  SynthRun r{size, spp, bounces};
  const std::string out = fmt::format("{}/bench-{}-{}-{}.btf", dir, size, spp, bounces);
  const std::string cmd = fmt::format("/proc/{}/exe btf synth --material {} --size {} --sampling ubo2003 --spp {} --bounces {} "
                                      "--quiet -o {} 2>&1", ::getpid(), material, size, spp, bounces, out);
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char line[1024];
  while (std::fgets(line, sizeof line, p)) {
    const char* s = std::strstr(line, "views, ");
    if (s && std::sscanf(s, "views, %lf s, %lf Mrays/s", &r.seconds, &r.mrays) == 2) {
      const char* m = std::strstr(line, "peak memory ");
      if (m && std::sscanf(m, "peak memory %lf MB", &r.peak_mb) == 1) r.ok = true;
    }
  }
  ::pclose(p);
  std::remove(out.c_str());
  return r;
}

int bench_btf(bool full, bool json) {
  namespace rb = roadlux::btf;
  rb::MaterialError me;
  auto m = rb::make_material("asphalt-dry", nlohmann::json::object(), 128, 1, "bench", &me);
  if (!m) return 4;
  const double embree = rb::embree_baseline_rays_per_second(*m, 4'000'000);
  const double embree_shadow = rb::embree_baseline_rays_per_second(*m, 4'000'000, 1, true);
  const std::string dir = std::filesystem::temp_directory_path().string();
  std::vector<SynthRun> runs;
  std::vector<std::array<int, 3>> plan = {{32, 1, 0}, {64, 1, 0}, {128, 1, 0}, {64, 2, 0}, {64, 4, 0}, {64, 1, 1}, {64, 1, 2}};
  if (full) plan.push_back({256, 1, 0});
  for (const auto& [size, spp, bounces] : plan) {
    fmt::print(stderr, "bench btf: synth asphalt-dry size {} spp {} bounces {} ...\n", size, spp, bounces);
    runs.push_back(synth_child("asphalt-dry", size, spp, bounces, dir));
    if (!runs.back().ok) {
      fmt::print(stderr, "roadlux bench btf: the synth run failed\n");
      return 4;
    }
  }
  if (json) {
    nlohmann::json j = {{"embree_closest_hit_mrays_per_s", embree / 1e6}, {"embree_occlusion_mrays_per_s", embree_shadow / 1e6},
                        {"runs", nlohmann::json::array()}};
    for (const auto& r : runs)
      j["runs"].push_back({{"size", r.size}, {"spp", r.spp}, {"bounces", r.bounces}, {"seconds", r.seconds},
                           {"mrays_per_s", r.mrays}, {"peak_mb", r.peak_mb}});
    fmt::print("{}\n", j.dump());
    return 0;
  }
  fmt::print("btf synth, asphalt-dry, UBO2003 (81 x 81), {} threads:\n", std::thread::hardware_concurrency());
  fmt::print("  Embree alone on the same scene: closest-hit {:.2f} Mrays/s, occlusion {:.2f} Mrays/s\n", embree / 1e6,
             embree_shadow / 1e6);
  fmt::print("  (synth's rays are mostly occlusion rays: 81 shadow rays for each primary hit)\n");
  const double mix = embree_shadow;  // the relevant baseline
  fmt::print("  {:>5} {:>4} {:>8} {:>10} {:>10} {:>18} {:>10}\n", "size", "spp", "bounces", "seconds", "Mrays/s",
             "of Embree occl.", "peak MB");
  for (const auto& r : runs)
    fmt::print("  {:>5} {:>4} {:>8} {:>10.2f} {:>10.2f} {:>17.0f}% {:>10.0f}\n", r.size, r.spp, r.bounces, r.seconds, r.mrays,
               100.0 * r.mrays * 1e6 / mix, r.peak_mb);
  return 0;
}

// `roadlux btf compress` in a child process: its seconds and peak memory.
struct CompressRun {
  std::string label, file;
  double seconds = 0, peak_mb = 0;
  bool ok = false;
};

CompressRun compress_child(const std::string& in, const std::string& label, const std::string& args, const std::string& file) {
  CompressRun r{label, file};
  const std::string cmd = fmt::format("/proc/{}/exe btf compress {} {} --quiet -o {} 2>&1", ::getpid(), in, args, file);
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char line[1024];
  while (std::fgets(line, sizeof line, p)) {
    const char* s = std::strstr(line, "against 8-bit RGB), ");
    if (s && std::sscanf(s, "against 8-bit RGB), %lf s, peak memory %lf MB", &r.seconds, &r.peak_mb) == 2) r.ok = true;
  }
  ::pclose(p);
  return r;
}

int bench_btfc(const std::string& input, int size, bool json) {
  namespace rb = roadlux::btf;
  const std::string dir = std::filesystem::temp_directory_path().string();
  std::string in = input;
  if (in.empty()) {
    in = fmt::format("{}/bench-btfc-{}.btf", dir, size);
    fmt::print(stderr, "bench btfc: synthesising asphalt-dry {}x{} UBO2003 ...\n", size, size);
    const std::string cmd = fmt::format("/proc/{}/exe btf synth --material asphalt-dry --size {} --sampling ubo2003 --spp 1 --quiet -o {} > /dev/null",
                                        ::getpid(), size, in);
    if (std::system(cmd.c_str()) != 0) return 4;
  }
  // Baseline: one pass that only reads (and decompresses) the input.
  rb::BtfError be;
  auto reader = rb::BtfReader::open(in, &be);
  if (!reader) {
    fmt::print(stderr, "roadlux bench btfc: {}\n", be.message);
    return 4;
  }
  const auto t0 = Clock::now();
  std::vector<float> chunk;
  double sink = 0;
  for (size_t i = 0; i < reader->chunk_count(); ++i) {
    size_t first = 0, count = 0;
    if (!reader->read_chunk(i, &chunk, &first, &count, &be)) return 4;
    sink += chunk[0];
  }
  const double read_s = std::chrono::duration<double>(Clock::now() - t0).count();
  // The optimum of a rank-c approximation, where the exact spectrum is affordable (N <= 4096):
  // eigenvalues of the N x N Gram matrix X X^T are the squared singular values of X.
  std::vector<double> sv2;
  const size_t N = reader->header().texel_count(), M = reader->header().values_per_texel();
  if (N <= 4096) {
    Eigen::MatrixXf X(static_cast<Eigen::Index>(N), static_cast<Eigen::Index>(M));
    for (size_t i = 0; i < reader->chunk_count(); ++i) {
      size_t first = 0, count = 0;
      if (!reader->read_chunk(i, &chunk, &first, &count, &be)) return 4;
      for (size_t t = 0; t < count; ++t)
        X.row(static_cast<Eigen::Index>(first + t)) = Eigen::Map<const Eigen::RowVectorXf>(&chunk[t * M], static_cast<Eigen::Index>(M));
    }
    const Eigen::MatrixXd Xd = X.cast<double>();
    const Eigen::MatrixXd G = Xd * Xd.transpose();  // in double: a float Gram is off by ~1e-3
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(G, Eigen::EigenvaluesOnly);
    for (Eigen::Index k = eig.eigenvalues().size() - 1; k >= 0; --k) sv2.push_back(std::max(eig.eigenvalues()(k), 0.0));
  }
  auto optimum_rmse = [&](int c) {
    double tail = 0;
    for (size_t k = static_cast<size_t>(c); k < sv2.size(); ++k) tail += sv2[k];
    return std::sqrt(tail / (static_cast<double>(N) * static_cast<double>(M)));
  };
  // The paper's cmf at 256 clusters, and PCA and local PCA at about the same size.
  const std::vector<std::pair<std::string, std::string>> plan = {
      {"cmf k=256", "--method cmf --clusters 256"},
      {"pca c=4", "--method pca --components 4"},
      {"lpca k=4 c=1", "--method lpca --clusters 4 --components 1"},
      {"pca c=8", "--method pca --components 8"},
      {"cmf k=64", "--method cmf --clusters 64"}};
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& [label, args] : plan) {
    fmt::print(stderr, "bench btfc: {} ...\n", label);
    const std::string file = fmt::format("{}/bench-{}.btfc", dir, rows.size());
    const CompressRun cr = compress_child(in, label, args, file);
    if (!cr.ok) return 4;
    std::string err;
    auto c = rb::read_btfc(file, &err);
    rb::ErrorReport er;
    if (!c || !rb::evaluate(in, *c, &er, &err)) {
      fmt::print(stderr, "roadlux bench btfc: {}\n", err);
      return 4;
    }
    const double bytes = static_cast<double>(std::filesystem::file_size(file));
    const double values = static_cast<double>(c->width) * c->height * c->lights.size() * c->views.size() * 3;
    if (!sv2.empty() && label.rfind("pca c=", 0) == 0) {
      const double opt = optimum_rmse(std::stoi(label.substr(6)));
      fmt::print(stderr, "bench btfc: {}: RMSE {:.6g}, optimum of a truncated SVD {:.6g}, ratio {:.4f}\n", label, er.rmse, opt,
                 er.rmse / opt);
    }
    rows.push_back({{"method", label}, {"bytes", bytes}, {"ratio_8bit", values / bytes}, {"rmse", er.rmse}, {"psnr_db", er.psnr_db},
                    {"rmse_grazing", er.rmse_grazing}, {"compress_seconds", cr.seconds}, {"compress_over_read", cr.seconds / read_s},
                    {"peak_memory_mb", cr.peak_mb}, {"decode_ns_per_sample", er.decode_ns_per_sample}});
    std::remove(file.c_str());
  }
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"input", in}, {"read_pass_seconds", read_s}, {"results", rows}}.dump());
    return sink == -1 ? 1 : 0;
  }
  fmt::print("btf compression of {} ({}x{}, {} lights x {} views); one read pass: {:.1f} s\n", in, reader->header().width,
             reader->header().height, reader->header().lights.size(), reader->header().views.size(), read_s);
  fmt::print("  {:<14} {:>10} {:>9} {:>10} {:>8} {:>10} {:>9} {:>9} {:>10}\n", "method", "bytes", "ratio", "RMSE", "PSNR",
             "compress", "x read", "peak MB", "decode ns");
  for (const auto& r : rows)
    fmt::print("  {:<14} {:>10.0f} {:>8.0f}:1 {:>10.5f} {:>7.1f} {:>9.1f}s {:>9.1f} {:>9.0f} {:>10.1f}\n", r["method"].get<std::string>(),
               r["bytes"].get<double>(), r["ratio_8bit"].get<double>(), r["rmse"].get<double>(), r["psnr_db"].get<double>(),
               r["compress_seconds"].get<double>(), r["compress_over_read"].get<double>(), r["peak_memory_mb"].get<double>(),
               r["decode_ns_per_sample"].get<double>());
  return sink == -1 ? 1 : 0;
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("bench", "Measurements that print their figures");
  cmd->require_subcommand(1);
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "Print one JSON object per measurement");

  auto n = std::make_shared<int>(200000);
  auto* codec = cmd->add_subcommand("codec", "Messages decoded and validated per second");
  codec->add_option("-n", *n, "Messages")->capture_default_str();
  codec->callback([n, json] {
    if (int rc = bench_codec(*n, *json)) throw CLI::RuntimeError(rc);
  });

  auto size = std::make_shared<std::string>("640x480");
  auto poses = std::make_shared<int>(200);
  auto fps = std::make_shared<double>(0.0);
  auto png = std::make_shared<bool>(false);
  auto* lat = cmd->add_subcommand("latency", "Latency from send to a captured frame that reflects it");
  lat->add_option("--size", *size, "Frame size")->capture_default_str();
  lat->add_option("--poses", *poses, "Poses to send")->capture_default_str();
  lat->add_option("--fps", *fps, "Server frame pacing; 0 renders on arrival")->capture_default_str();
  lat->add_flag("--png", *png, "Also encode and return the PNG (the full `ctl capture` path)");
  lat->callback([size, poses, fps, png, json] {
    int w = 0, h = 0;
    parse_size(*size, &w, &h);
    if (int rc = bench_latency(w, h, *poses, *fps, *png, *json)) throw CLI::RuntimeError(rc);
  });

  auto fsize = std::make_shared<std::string>("1280x1024");
  auto frames = std::make_shared<int>(30);
  auto* fr = cmd->add_subcommand("frame", "Frame time of the baseline renderer");
  fr->add_option("--size", *fsize, "Frame size")->capture_default_str();
  fr->add_option("--frames", *frames, "Frames per variant and round")->capture_default_str();
  auto* lampb = cmd->add_subcommand("lamp", "IES parse time (1 MB) and a 500x500 isolux grid with two lamps");
  lampb->callback([json] {
    if (int rc = bench_lamp(*json)) throw CLI::RuntimeError(rc);
  });
  auto full = std::make_shared<bool>(false);
  auto* btfb = cmd->add_subcommand("btf", "BTF synthesis: rays/s against Embree alone; time and memory against size, spp, bounces");
  btfb->add_flag("--full", *full, "Also the 256 x 256 UBO2003 run (about a minute)");
  btfb->callback([full, json] {
    if (int rc = bench_btf(*full, *json)) throw CLI::RuntimeError(rc);
  });
  auto input = std::make_shared<std::string>();
  auto bsize = std::make_shared<int>(256);
  auto* btfc = cmd->add_subcommand("btfc", "BTF compression: size, error, time against one read pass, memory, decode time");
  btfc->add_option("--input", *input, "A .btf to compress (default: synthesise asphalt-dry)")->check(CLI::ExistingFile);
  btfc->add_option("--size", *bsize, "Size of the synthesised BTF")->capture_default_str();
  btfc->callback([input, bsize, json] {
    if (int rc = bench_btfc(*input, *bsize, *json)) throw CLI::RuntimeError(rc);
  });
  for (auto* sub : {codec, lat, fr, lampb, btfb, btfc}) sub->fallthrough();  // `bench frame --json` as well as `bench --json frame`
  fr->callback([fsize, frames, json] {
    int w = 0, h = 0;
    parse_size(*fsize, &w, &h);
    if (int rc = bench_frame(w, h, *frames, *json)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::visual_server
