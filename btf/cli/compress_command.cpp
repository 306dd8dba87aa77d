// roadlux btf compress / decode / eval / sweep.

#include <cmath>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/btf/cli.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/mesostructure.hpp"
#include "roadlux/btf/synth.hpp"
#include "roadlux/support/progress.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/plot.hpp"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

namespace roadlux::btf {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& m) { throw CLI::RuntimeError("roadlux btf: " + m, 2); }

void run_plots(const fs::path& report, const fs::path& dir) {
  if (auto r = support::run_plot_script("plot_compression.py", {report.string(), dir.string()}); !r) fail(r.message());
}

nlohmann::json result_json(const std::string& file, const Compressed& c, const ErrorReport& e, uint64_t file_bytes) {
  const double values = static_cast<double>(c.width) * c.height * c.lights.size() * c.views.size() * 3;
  auto params = nlohmann::json::parse(c.params_json);
  return {{"file", file},
          {"method", method_name(c.method)},
          {"params", params},
          {"bytes", file_bytes},
          {"payload_bytes", btfc_payload_bytes(c)},
          {"ratio_8bit", values / static_cast<double>(file_bytes)},
          {"ratio_float", values * 4 / static_cast<double>(file_bytes)},
          {"rmse", e.rmse},
          {"psnr_db", e.psnr_db},
          {"max_abs_error", e.max_abs},
          {"peak_value", e.peak},
          {"max_decoded", e.max_decoded},
          {"target_peak", e.target_peak},
          {"rel_rmse", e.rel_rmse},
          {"rmse_mirror", e.rmse_mirror},
          {"mirror_pairs", e.mirror_pairs},
          {"rmse_vs_target", e.rmse_vs_target},
          {"rel_err_above_floor", e.rel_err_above_floor},
          {"rel_floor", e.rel_floor},
          {"noise_floor", e.noise_floor >= 0 ? nlohmann::json(e.noise_floor) : nlohmann::json(nullptr)},
          {"rel_noise_floor", e.rel_noise_floor >= 0 ? nlohmann::json(e.rel_noise_floor) : nlohmann::json(nullptr)},
          {"reference", e.reference.empty() ? nlohmann::json(nullptr) : nlohmann::json(e.reference)},
          {"primary", e.reference.empty() ? "rel_rmse (against the source: give --reference for the primary figure)"
                                          : "rel_rmse against the reference"},
          {"rmse_grazing", e.rmse_grazing},
          {"thetas_deg", e.thetas},
          {"rmse_by_theta_i", e.rmse_by_theta_i},
          {"rmse_by_theta_o", e.rmse_by_theta_o},
          {"compress_seconds", params.value("compress_seconds", 0.0)},
          {"peak_memory_mb", params.value("peak_memory_mb", 0.0)},
          {"decode_ns_per_sample", e.decode_ns_per_sample},
          {"water_layer", e.water_layer ? nlohmann::json{{"rel_rmse_btf", e.rel_rmse_btf >= 0 ? nlohmann::json(e.rel_rmse_btf) : nlohmann::json(nullptr)},
                                                         {"visibility_rmse", e.water_rmse >= 0 ? nlohmann::json(e.water_rmse) : nlohmann::json(nullptr)},
                                                         {"visibility_noise", e.water_noise >= 0 ? nlohmann::json(e.water_noise) : nlohmann::json(nullptr)},
                                                         {"bytes", e.water_bytes},
                                                         {"figures", "rmse, rel_rmse, max_decoded... are of the total B + W B_water"}}
                                        : nlohmann::json(nullptr)}};
}

void write_report(const fs::path& dir, const nlohmann::json& results, bool plots) {
  fs::create_directories(dir);
  const fs::path report = dir / "report.json";
  if (auto w = support::write_file_atomically(report, nlohmann::json{{"results", results}}.dump(2) + "\n"); !w)
    fail(w.message());
  if (plots) run_plots(report, dir);
}

CompressOptions options_for(const std::string& method, int clusters, int components) {
  CompressOptions o;
  if (method == "cmf") o.method = Method::kCmf;
  else if (method == "pca") o.method = Method::kPca;
  else if (method == "lpca") o.method = Method::kLpca;
  else fail(fmt::format("--method {}: expected cmf, pca or lpca", method));
  o.clusters = clusters;
  o.components = components;
  return o;
}

}  // namespace

void add_compress_commands(CLI::App& btf) {
  {
    struct O {
      std::string in, out, method = "cmf";
      int clusters = -1, components = 8, h_res = 14;
      double max_overshoot = 4.0;
      bool divide_hd = false, quiet = false, plain_svd = false;
      uint64_t seed = 1;
      int water_rank = 2;
      double cluster_power = 3.0;
    };
    auto o = std::make_shared<O>();
    auto* c = btf.add_subcommand("compress", "Compress a .btf: cmf (the seed paper's pipeline), pca or lpca");
    c->add_option("in", o->in, "Input .btf")->required()->check(CLI::ExistingFile);
    c->add_option("--method", o->method, "cmf | pca | lpca")->capture_default_str();
    c->add_option("--clusters", o->clusters, "cmf: maps per factor (256); lpca: clusters (16)");
    c->add_option("--components", o->components, "pca, lpca: components")->capture_default_str();
    c->add_option("--h-resolution", o->h_res, "cmf: H parabolic map side")->capture_default_str();
    c->add_flag("--divide-by-hd", o->divide_hd, "cmf: divide by the rank-1 H D and keep D (4 factors) instead of H alone");
    c->add_option("--max-overshoot", o->max_overshoot,
                  "cmf: no decoded value of a texel exceeds this multiple of its peak (1.1: within 10 %)")
        ->check(CLI::Range(1.0, 1e6))
        ->capture_default_str();
    c->add_flag("--plain-svd", o->plain_svd, "cmf: keep the SVD of A / H without the least-squares refinement");
    c->add_option("--cluster-power", o->cluster_power, "cmf: k-means distances on factor^(1/P): 1 plain k-means, 2 Hellinger, 3 (default) halves the wet error")
        ->check(CLI::Range(1.0, 8.0))
        ->capture_default_str();
    c->add_option("--seed", o->seed, "Seed for k-means++ and random projections")->capture_default_str();
    c->add_option("--water-rank", o->water_rank,
                  "A source with a water layer: principal components of its visibility kept (0: the mean alone)")
        ->check(CLI::Range(0, kMaxWaterRank))
        ->capture_default_str();
    c->add_flag("--quiet", o->quiet, "No progress bar");
    c->add_option("-o,--out", o->out, "Output .btfc")->required();
    c->callback([o, c] {
      if (c->count("--cluster-power") && o->method != "cmf") fail("--cluster-power applies to cmf only");
      CompressOptions co = options_for(o->method, o->clusters > 0 ? o->clusters : (o->method == "lpca" ? 16 : 256), o->components);
      co.h_resolution = o->h_res;
      co.divide_by_hd = o->divide_hd;
      co.refine_als = !o->plain_svd;
      co.max_overshoot = o->max_overshoot;
      co.seed = o->seed;
      co.water_rank = o->water_rank;
      co.water_rank_given = c->count("--water-rank") > 0;
      co.cluster_power = o->cluster_power;
      std::string stage;
      std::unique_ptr<support::ProgressBar> bar;
      co.progress = [&](const std::string& s, double d, double t) {
        if (o->quiet) return;
        if (s != stage) stage = s, bar = std::make_unique<support::ProgressBar>(s);
        bar->update(d, t);
      };
      auto made = compress(o->in, co);
      if (!made) fail(made.message());
      const Compressed& cb = *made;
      if (auto w = write_btfc(o->out, cb); !w) fail(w.message());
      const auto p = nlohmann::json::parse(cb.params_json);
      fmt::print("{}: {} {} bytes ({:.1f}:1 against 8-bit RGB), {:.1f} s, peak memory {:.0f} MB\n", o->out,
                 method_name(cb.method), fs::file_size(o->out),
                 static_cast<double>(cb.width) * cb.height * cb.lights.size() * cb.views.size() * 3 / fs::file_size(o->out),
                 p.value("compress_seconds", 0.0), p.value("peak_memory_mb", 0.0));
    });
  }
  {
    struct O {
      std::string in, out;
      int light = 0, view = 0;
    };
    auto o = std::make_shared<O>();
    auto* c = btf.add_subcommand("decode", "Decode one light/view image of a .btfc (the shader's arithmetic on the CPU)");
    c->add_option("in", o->in, "Input .btfc")->required()->check(CLI::ExistingFile);
    c->add_option("--light", o->light, "Light direction index")->required();
    c->add_option("--view", o->view, "View direction index")->required();
    c->add_option("-o,--out", o->out, "Output .png (apparent albedo) or .exr (B)")->required();
    c->callback([o] {
      auto cb = read_btfc(o->in);
      if (!cb) fail(cb.message());
      if (o->light < 0 || o->light >= static_cast<int>(cb->lights.size()) || o->view < 0 || o->view >= static_cast<int>(cb->views.size()))
        fail(fmt::format("--light must be in 0..{} and --view in 0..{}", cb->lights.size() - 1, cb->views.size() - 1));
      auto made = Decoder::create(*cb);
      if (!made) fail(o->in + ": " + made.message());
      auto& dec = *made;
      const int w = cb->width, h = cb->height;
      std::vector<float> img(static_cast<size_t>(w) * h * 3);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          dec->sample(static_cast<size_t>(y) * w + x, static_cast<size_t>(o->light), static_cast<size_t>(o->view),
                      &img[(static_cast<size_t>(h - 1 - y) * w + x) * 3]);
      const bool png = fs::path(o->out).extension() == ".png";
      if (png) {
        const double ct = std::max(std::cos(cb->lights[static_cast<size_t>(o->light)].theta_deg * 3.14159265358979 / 180.0), 0.1);
        for (float& v : img) v = std::min(static_cast<float>(v * 3.14159265358979 / ct), 1.0f);
      }
      OIIO::ImageBuf buf(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT), img.data());
      OIIO::ImageBuf outb = png ? OIIO::ImageBufAlgo::colorconvert(buf, "linear", "sRGB") : buf;
      support::AtomicFile file(o->out, support::AtomicFile::Extension::kKeep);
      if (!outb.write(file.temp_path().string(), png ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT))
        fail("cannot write " + o->out + ": " + outb.geterror());
      if (auto done = file.commit(); !done) fail(done.message());
      fmt::print("{}\n", o->out);
    });
  }
  {
    // R_L (EN 1436) of a marking: the luminance it sends towards the eye over the illuminance
    // perpendicular to the light (the BTF's B), lamp and eye on the same side, at distances along
    // the road from a lamp and an eye at given heights (at 30 m, 0.65 m and 1.2 m give the
    // standard's 1.24 and 2.29 deg); for a material's virtual acquisition at those directions and
    // for .btfc files as a renderer decodes them between their samples (btf::sample_between).
    struct O {
      std::vector<std::string> files;
      std::string material = "marking-paint";
      int size = 64, spp = 16;
      uint64_t seed = 1;
      double lamp_height = 0.65, eye_height = 1.2;
      std::vector<double> distances{30.0, 10.0, 5.0};
    };
    auto o = std::make_shared<O>();
    auto* c = btf.add_subcommand("retro", "Retroreflection R_L (EN 1436, mcd m-2 lx-1) of a material's acquisition and of .btfc files, "
                                          "lamp and eye behind the marking");
    c->add_option("files", o->files, ".btfc files to decode there too")->check(CLI::ExistingFile);
    c->add_option("--material", o->material, "Built-in material acquired at those directions")->capture_default_str();
    c->add_option("--size", o->size, "Texels a side of the acquisition")->capture_default_str()->check(CLI::Range(4, 256));
    c->add_option("--spp", o->spp, "Samples a texel of the acquisition")->capture_default_str()->check(CLI::Range(1, 64));
    c->add_option("--seed", o->seed, "The material's and the acquisition's seed")->capture_default_str();
    c->add_option("--lamp-height", o->lamp_height, "m above the road")->capture_default_str()->check(CLI::Range(0.01, 10.0));
    c->add_option("--eye-height", o->eye_height, "m above the road")->capture_default_str()->check(CLI::Range(0.01, 10.0));
    c->add_option("--distances", o->distances, "m along the road from the lamp and the eye")
        ->capture_default_str()
        ->check(CLI::Range(0.1, 10000.0))
        ->expected(1, 16);
    c->callback([o] {
      constexpr double kDeg = 180.0 / 3.14159265358979323846;
      auto m = make_material(o->material, nlohmann::json::object(), o->size, o->seed, "--material");
      if (!m) fail(m.message());
      // Towards the light and towards the eye: both back along -t, at their elevations.
      SynthOptions so;
      so.size = o->size;
      so.spp = o->spp;
      so.seed = o->seed;
      for (double d : o->distances) {
        so.lights.push_back({90.0 - std::atan(o->lamp_height / d) * kDeg, 180.0});
        so.views.push_back({90.0 - std::atan(o->eye_height / d) * kDeg, 180.0});
      }
      const size_t n = o->distances.size(), texels = static_cast<size_t>(o->size) * o->size;
      auto luminance = [](const float* rgb) { return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]; };
      std::vector<double> synth(n, 0.0);
      auto st = synthesize(*m, so, [&](const float* v, size_t count) -> Result<void> {
        for (size_t t = 0; t < count; ++t)
          for (size_t k = 0; k < n; ++k) synth[k] += luminance(&v[t * n * n * 3 + (k * n + k) * 3]) / static_cast<double>(texels);
        return {};
      });
      if (!st) fail(st.message());
      std::vector<std::vector<double>> decoded(o->files.size(), std::vector<double>(n, 0.0));
      for (size_t f = 0; f < o->files.size(); ++f) {
        auto cb = read_btfc(o->files[f]);
        if (!cb) fail(cb.message());
        auto dec = Decoder::create(*cb);
        if (!dec) fail(o->files[f] + ": " + dec.message());
        const DirectionInterpolator lights(cb->lights), views(cb->views);
        const size_t tn = static_cast<size_t>(cb->width) * cb->height;
        for (size_t k = 0; k < n; ++k) {
          double sum = 0;
          for (size_t t = 0; t < tn; ++t) {
            float rgb[3];
            sample_between(**dec, lights, views, t, so.lights[k].vector(), so.views[k].vector(), rgb);
            sum += luminance(rgb);
          }
          decoded[f][k] = sum / static_cast<double>(tn);
        }
      }
      fmt::print("R_L, mcd m-2 lx-1 (lamp {} m, eye {} m above the road, behind the marking; {} {}x{} at spp {}, seed {}):\n",
                 o->lamp_height, o->eye_height, o->material, o->size, o->size, o->spp, o->seed);
      for (size_t k = 0; k < n; ++k) {
        fmt::print("  {:7.1f} m (light {:.2f} deg, eye {:.2f} deg above): {} {:8.0f}", o->distances[k], 90.0 - so.lights[k].theta_deg,
                   90.0 - so.views[k].theta_deg, o->material, 1e3 * synth[k]);
        for (size_t f = 0; f < o->files.size(); ++f) fmt::print("   {} {:8.0f}", fs::path(o->files[f]).filename().string(), 1e3 * decoded[f][k]);
        fmt::print("\n");
      }
    });
  }
  {
    struct O {
      std::string in, report, reference, held_out;
      std::vector<std::string> compressed;
      bool no_plots = false;
    };
    auto o = std::make_shared<O>();
    auto* c = btf.add_subcommand("eval", "Error, size, ratio and times of .btfc files against their .btf: report.json and plots");
    c->add_option("in", o->in, "The source .btf")->required()->check(CLI::ExistingFile);
    c->add_option("compressed", o->compressed, ".btfc files")->required()->check(CLI::ExistingFile);
    c->add_option("--reference", o->reference,
                  "The same material converged (e.g. --spp 16 or 64): errors against it, and the source's noise floor")
        ->check(CLI::ExistingFile);
    c->add_option("--held-out", o->held_out,
                  "The same material and size acquired at other directions (e.g. --sampling ubo2014): decoded there by "
                  "direction interpolation, against nearest-sample lookup")
        ->check(CLI::ExistingFile);
    c->add_option("--report", o->report, "Output directory")->required();
    c->add_flag("--no-plots", o->no_plots, "Skip the plots");
    c->callback([o] {
      nlohmann::json results = nlohmann::json::array();
      for (const auto& f : o->compressed) {
        auto cb = read_btfc(f);
        if (!cb) fail(cb.message());
        auto evaluated = evaluate(o->in, *cb, o->reference);
        if (!evaluated) fail(f + ": " + evaluated.message());
        const ErrorReport& er = *evaluated;
        results.push_back(result_json(f, *cb, er, fs::file_size(f)));
        if (!o->held_out.empty()) {
          auto ho = evaluate_held_out(o->held_out, *cb);
          if (!ho) fail(f + ": " + ho.message());
          results.back()["held_out"] = {{"file", ho->file},          {"lights", ho->lights},
                                        {"views", ho->views},        {"rmse", ho->rmse},
                                        {"rel_rmse", ho->rel_rmse},  {"rmse_nearest", ho->rmse_nearest},
                                        {"rel_rmse_nearest", ho->rel_rmse_nearest},
                                        {"interpolation", "modified Shepard over the 4 nearest directions (light and view)"}};
          fmt::print("{}: held-out {}x{} directions: rmse {:.4g} interpolated, {:.4g} nearest; rel_rmse {:.4g} / {:.4g}\n", f,
                     ho->lights, ho->views, ho->rmse, ho->rmse_nearest, ho->rel_rmse, ho->rel_rmse_nearest);
        }
        fmt::print("{}: {} rel_rmse {:.4g}{}, rmse {:.4g}, mirror pairs {:.4g}, psnr {:.1f} dB, largest {:.4g} (peak {:.4g}), {:.0f}:1{}\n", f,
                   method_name(cb->method), er.rel_rmse, o->reference.empty() ? " (vs source)" : " (vs reference)", er.rmse_vs_target,
                   er.rmse_mirror, er.psnr_db, er.max_decoded, er.peak, results.back()["ratio_8bit"].get<double>(),
                   er.noise_floor >= 0 ? fmt::format(", input noise floor {:.4g} (rel_rmse {:.4g})", er.noise_floor, er.rel_noise_floor)
                                       : std::string());
        if (er.water_layer)
          fmt::print("{}: with the water layer ({} bytes): the BTF alone rel_rmse {}, visibility rmse {:.4g}{}\n", f, er.water_bytes,
                     er.rel_rmse_btf >= 0 ? fmt::format("{:.4g}", er.rel_rmse_btf) : std::string("-"), er.water_rmse,
                     er.water_noise >= 0 ? fmt::format(" (the input's own {:.4g})", er.water_noise) : std::string());
      }
      write_report(o->report, results, !o->no_plots);
      fmt::print("{}/report.json\n", o->report);
    });
  }
  {
    struct O {
      std::string in, report, reference;
      bool quick = false, no_plots = false;
    };
    auto o = std::make_shared<O>();
    auto* c = btf.add_subcommand("sweep", "Each method over a range of parameters: error against ratio and run time");
    c->add_option("in", o->in, "The source .btf")->required()->check(CLI::ExistingFile);
    c->add_option("--reference", o->reference,
                  "The same material converged (higher spp): every point scored against it, the plots draw the input's noise")
        ->check(CLI::ExistingFile);
    c->add_option("--report", o->report, "Output directory")->required();
    c->add_flag("--quick", o->quick, "Fewer points (for tests)");
    c->add_flag("--no-plots", o->no_plots, "Skip the plots");
    c->callback([o] {
      struct Point {
        std::string method;
        int k, c;
      };
      std::vector<Point> points;
      const std::vector<int> ks = o->quick ? std::vector<int>{16, 64} : std::vector<int>{16, 64, 256, 1024};
      const std::vector<int> cs = o->quick ? std::vector<int>{1, 4} : std::vector<int>{1, 2, 4, 8, 16, 32};
      for (int k : ks) points.push_back({"cmf", k, 0});
      for (int c2 : cs) points.push_back({"pca", 0, c2});
      for (int k : (o->quick ? std::vector<int>{4} : std::vector<int>{4, 16, 64}))
        for (int c2 : (o->quick ? std::vector<int>{2} : std::vector<int>{2, 8})) points.push_back({"lpca", k, c2});
      fs::create_directories(o->report);
      nlohmann::json results = nlohmann::json::array();
      support::ProgressBar bar("sweep");
      for (size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        CompressOptions co = options_for(p.method, p.k, p.c);
        const std::string file = (fs::path(o->report) / fmt::format("{}-k{}-c{}.btfc", p.method, p.k, p.c)).string();
        auto made = compress(o->in, co);
        if (!made) fail(made.message());
        const Compressed& cb = *made;
        if (auto w = write_btfc(file, cb); !w) fail(w.message());
        auto evaluated = evaluate(o->in, cb, o->reference);
        if (!evaluated) fail(evaluated.message());
        const ErrorReport& er = *evaluated;
        results.push_back(result_json(file, cb, er, fs::file_size(file)));
        bar.update(static_cast<double>(i + 1), static_cast<double>(points.size()));
      }
      write_report(o->report, results, !o->no_plots);
      fmt::print("{}/report.json ({} points)\n", o->report, results.size());
    });
  }
}

}  // namespace roadlux::btf
