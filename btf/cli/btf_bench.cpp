// roadlux bench btf|btfc: virtual acquisition (rays/s against Embree alone; time and memory
// against size, spp, bounces) and compression (size, error, time against one read pass).

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/cli.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/synth.hpp"

namespace roadlux::btf {
namespace {

using Clock = std::chrono::steady_clock;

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
  auto m = rb::make_material("asphalt-dry", nlohmann::json::object(), 128, 1, "bench");
  if (!m) {
    fmt::print(stderr, "roadlux bench btf: {}\n", m.message());
    return 4;
  }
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
  auto opened = rb::BtfReader::open(in);
  if (!opened) {
    fmt::print(stderr, "roadlux bench btfc: {}\n", opened.message());
    return 4;
  }
  auto& reader = *opened;
  const auto t0 = Clock::now();
  std::vector<float> chunk;
  double sink = 0;
  for (size_t i = 0; i < reader->chunk_count(); ++i) {
    size_t first = 0, count = 0;
    if (!reader->read_chunk(i, &chunk, &first, &count)) return 4;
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
      if (!reader->read_chunk(i, &chunk, &first, &count)) return 4;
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
    auto c = rb::read_btfc(file);
    auto evaluated = c ? rb::evaluate(in, *c) : Result<rb::ErrorReport>(c.error());
    if (!evaluated) {
      fmt::print(stderr, "roadlux bench btfc: {}\n", evaluated.message());
      return 4;
    }
    const rb::ErrorReport& er = *evaluated;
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

void add_btf_bench_commands(CLI::App& bench) {
  auto full = std::make_shared<bool>(false);
  auto* btfb = bench.add_subcommand("btf", "BTF synthesis: rays/s against Embree alone; time and memory against size, spp, bounces");
  btfb->add_flag("--full", *full, "Also the 256 x 256 UBO2003 run (about a minute)");
  btfb->fallthrough();
  btfb->callback([full, btfb] {
    if (int rc = bench_btf(*full, btfb->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });
  auto input = std::make_shared<std::string>();
  auto bsize = std::make_shared<int>(256);
  auto* btfc = bench.add_subcommand("btfc", "BTF compression: size, error, time against one read pass, memory, decode time");
  btfc->add_option("--input", *input, "A .btf to compress (default: synthesise asphalt-dry)")->check(CLI::ExistingFile);
  btfc->add_option("--size", *bsize, "Size of the synthesised BTF")->capture_default_str();
  btfc->fallthrough();
  btfc->callback([input, bsize, btfc] {
    if (int rc = bench_btfc(*input, *bsize, btfc->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::btf
