// `roadlux btf ...` as a user runs it: the contract commands.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <numbers>

#include <nlohmann/json.hpp>

#include "../support/process.hpp"
#include "roadlux/btf/btf_file.hpp"

#include <fmt/format.h>

#include <OpenImageIO/imagebuf.h>

namespace fs = std::filesystem;
using roadlux::testing::run_command;
using namespace std::chrono_literals;

namespace {
const std::string kRoadlux = ROADLUX_EXE;
fs::path dir_for(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("roadlux-btfcli-" + name + "-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}
roadlux::testing::CommandResult btf(std::vector<std::string> args) {
  args.insert(args.begin(), {kRoadlux, "btf"});
  return run_command(args, 300s);
}
}  // namespace

TEST(BtfCliTest, SynthInfoSliceContract) {
  const fs::path d = dir_for("contract");
  const std::string out = (d / "wet.btf").string();
  auto s = btf({"synth", "--material", "asphalt-wet", "--size", "16", "--sampling", "ubo2003", "--spp", "2", "--bounces", "1",
                "--seed", "3", "-o", out, "--quiet"});
  ASSERT_EQ(s.exit_code, 0) << s.output;
  auto info = btf({"info", out, "--json"});
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const auto j = nlohmann::json::parse(info.output);
  EXPECT_EQ(j.at("width"), 16);
  EXPECT_EQ(j.at("height"), 16);
  EXPECT_EQ(j.at("num_lights"), 81);
  EXPECT_EQ(j.at("num_views"), 81);
  EXPECT_EQ(j.at("nonfinite"), 0);
  EXPECT_GE(j.at("min").get<double>(), 0.0);
  // The water's mirror is in the layer (F / Omega = 21..222 sr^-1 would be the peak with
  // --water-layer off); the GGX coat of the wet stone tops stays in the BTF, up to about 10.
  EXPECT_GT(j.at("max").get<double>(), 1.0);
  EXPECT_LT(j.at("max").get<double>(), 20.0);
  ASSERT_TRUE(j.contains("water_layer")) << info.output;
  EXPECT_GT(j["water_layer"]["mean_visibility"].get<double>(), 0.2);
  EXPECT_EQ(j["provenance"]["water_layer"], true);
  ASSERT_EQ(j.at("lights").size(), 81u);
  EXPECT_EQ(j.at("lights")[80], (nlohmann::json{75.0, 345.0}));
  EXPECT_EQ(j.at("views")[0], (nlohmann::json{0.0, 0.0}));
  // slice .exr keeps the stored values.
  const std::string exr = (d / "s.exr").string();
  auto sl = btf({"slice", out, "--light", "37", "--view", "47", "-o", exr});
  ASSERT_EQ(sl.exit_code, 0) << sl.output;
  auto b = roadlux::btf::read_btf(out);
  ASSERT_TRUE(b) << b.message();
  OIIO::ImageBuf img(exr);
  ASSERT_TRUE(img.read(0, 0, true, OIIO::TypeDesc::FLOAT));
  for (int y = 0; y < 16; y += 5)
    for (int x = 0; x < 16; x += 3) {
      float px[3];
      img.getpixel(x, y, px, 3);
      const size_t texel = static_cast<size_t>(15 - y) * 16 + x;  // image rows run down
      EXPECT_EQ(px[0], b->at(texel, 37, 47, 0));
    }
  // --with-water adds the layer: at the normal-incidence mirror pair, B + W F(0) / Omega.
  const std::string wexr = (d / "w.exr").string();
  auto ws = btf({"slice", out, "--light", "0", "--view", "0", "--with-water", "-o", wexr});
  ASSERT_EQ(ws.exit_code, 0) << ws.output;
  OIIO::ImageBuf wimg(wexr);
  ASSERT_TRUE(wimg.read(0, 0, true, OIIO::TypeDesc::FLOAT));
  const double omega = 2 * std::numbers::pi * (1 - std::cos(std::numbers::pi / 180.0));
  const double f0 = std::pow(0.333 / 2.333, 2);
  double lit = 0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      float px[3];
      wimg.getpixel(x, y, px, 3);
      const size_t texel = static_cast<size_t>(15 - y) * 16 + x;
      const double expect = b->at(texel, 0, 0, 1) + b->water.at(texel, 0) * f0 / omega;
      EXPECT_NEAR(px[1], expect, 1e-4 * expect + 1e-6) << x << ", " << y;
      lit += b->water.at(texel, 0);
    }
  EXPECT_GT(lit, 16.0);  // open water under much of the tile
  // A file without a layer says so.
  const std::string dry = (d / "dry.btf").string();
  ASSERT_EQ(btf({"synth", "--material", "asphalt-dry", "--size", "2", "--sampling", "ubo2003", "--spp", "1", "-o", dry, "--quiet"})
                .exit_code,
            0);
  auto none = btf({"slice", dry, "--light", "0", "--view", "0", "--with-water", "-o", wexr});
  EXPECT_NE(none.exit_code, 0);
  EXPECT_NE(none.output.find("has no water layer"), std::string::npos) << none.output;
  // Same seed, same bytes.
  const std::string again = (d / "wet2.btf").string();
  ASSERT_EQ(btf({"synth", "--material", "asphalt-wet", "--size", "16", "--sampling", "ubo2003", "--spp", "2", "--bounces", "1",
                 "--seed", "3", "-o", again, "--quiet"}).exit_code, 0);
  auto b2 = roadlux::btf::read_btf(again);
  ASSERT_TRUE(b2) << b2.message();
  EXPECT_EQ(b2->values, b->values);
  EXPECT_EQ(b2->water.visibility, b->water.visibility);
  EXPECT_FALSE(b->water.empty());
  EXPECT_EQ(btf({"sheet", out, "-o", (d / "sheet.png").string()}).exit_code, 0);
}

TEST(BtfCliTest, HeightfieldFromA16BitPng) {
  const fs::path d = dir_for("hf");
  // A 16-bit ramp in x: heights 0 .. 1 mm over a 5 cm tile.
  const int n = 32;
  std::vector<uint16_t> px(n * n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) px[y * n + x] = static_cast<uint16_t>(65535.0 * x / (n - 1));
  OIIO::ImageBuf hb(OIIO::ImageSpec(n, n, 1, OIIO::TypeDesc::UINT16), px.data());
  ASSERT_TRUE(hb.write((d / "h.png").string()));
  const std::string out = (d / "hf.btf").string();
  auto s = btf({"synth", "--heightfield", (d / "h.png").string(), "--height-scale", "0.001", "--albedo", "0.4", "--size", "8",
                "--sampling", "ubo2003", "--spp", "1", "-o", out, "--quiet"});
  ASSERT_EQ(s.exit_code, 0) << s.output;
  auto b = roadlux::btf::read_btf(out);
  ASSERT_TRUE(b) << b.message();
  // Overhead light and view on a 1.1 deg slope (apart from the drop at the wrap): rho/pi
  // cos(slope), within 1 %.
  double mean = 0;
  for (size_t t = 0; t < 64; ++t) mean += b->at(t, 0, 0, 1);
  mean /= 64;
  EXPECT_NEAR(mean, 0.4 / std::numbers::pi, 0.01 * 0.4 / std::numbers::pi);
}

TEST(BtfCliTest, VGrooveWithFlatFacetsIsExactAndProvenanceSaysSo) {
  // A periodic V-groove of 30 deg facets (16-bit PNG, 64 samples across a 5 cm tile, one
  // period). Light and view overhead, no bounces: each facet sends rho/pi cos(30 deg) back, so
  // with flat facets every texel is exactly that; smoothed normals round the ridge and the
  // valley and miss it there.
  const fs::path d = dir_for("vgroove");
  const int n = 64;
  const double tile = 0.05, slope = 30.0 * std::numbers::pi / 180.0;
  const double depth = std::tan(slope) * tile / 2;  // metres from ridge to valley
  std::vector<uint16_t> px(n * n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) px[y * n + x] = static_cast<uint16_t>(std::lround(65535.0 * std::abs(2.0 * x / n - 1.0)));
  OIIO::ImageBuf hb(OIIO::ImageSpec(n, n, 1, OIIO::TypeDesc::UINT16), px.data());
  ASSERT_TRUE(hb.write((d / "v.png").string()));
  const double exact = 0.4 / std::numbers::pi * std::cos(slope);
  double worst[2] = {0, 0};
  for (int smooth = 0; smooth < 2; ++smooth) {
    const std::string out = (d / (smooth ? "on.btf" : "off.btf")).string();
    auto s = btf({"synth", "--heightfield", (d / "v.png").string(), "--height-scale", std::to_string(depth), "--albedo", "0.4",
                  "--tile-size", std::to_string(tile), "--size", "16", "--sampling", "ubo2003", "--spp", "1", "--bounces", "0",
                  "--smooth-normals", smooth ? "on" : "off", "-o", out, "--quiet"});
    ASSERT_EQ(s.exit_code, 0) << s.output;
    auto b = roadlux::btf::read_btf(out);
    ASSERT_TRUE(b) << b.message();
    const auto prov = nlohmann::json::parse(b->header.provenance_json);
    EXPECT_EQ(prov["smooth_normals"], smooth == 1);
    EXPECT_EQ(prov["heightfield_resolution"], n);  // the image's own size, not the default for --size
    for (size_t t = 0; t < 256; ++t) worst[smooth] = std::max(worst[smooth], std::abs(b->at(t, 0, 0, 1) / exact - 1.0));
  }
  EXPECT_LT(worst[0], 0.01) << "flat facets: every texel rho/pi cos(30 deg)";
  EXPECT_GT(worst[1], 0.05) << "smoothed normals should miss at the ridge and valley";
}

TEST(BtfCliTest, BadInputGivesClearErrors) {
  const fs::path d = dir_for("bad");
  std::ofstream(d / "mat.json") << R"({"material": "asphalt-dry", "stone_cover": 3})";
  auto m = btf({"synth", "--material-file", (d / "mat.json").string(), "--size", "4", "-o", (d / "x.btf").string()});
  EXPECT_NE(m.exit_code, 0);
  EXPECT_NE(m.output.find("mat.json: stone_cover: expected a number in [0, 0.9], got 3"), std::string::npos) << m.output;
  EXPECT_FALSE(fs::exists(d / "x.btf"));
  std::ofstream(d / "junk.btf") << "not a btf";
  auto i = btf({"info", (d / "junk.btf").string()});
  EXPECT_NE(i.exit_code, 0);
  EXPECT_NE(i.output.find("junk.btf: not a roadlux .btf file"), std::string::npos) << i.output;
  auto nomat = btf({"synth", "--size", "4", "-o", (d / "y.btf").string()});
  EXPECT_NE(nomat.exit_code, 0);
  EXPECT_NE(nomat.output.find("--material"), std::string::npos) << nomat.output;
}

TEST(BtfCliTest, CompressEvalDecodeSweepContract) {
  const fs::path d = dir_for("compress");
  const std::string in = (d / "dry.btf").string();
  ASSERT_EQ(btf({"synth", "--material", "asphalt-dry", "--size", "12", "--sampling", "ubo2003", "--spp", "1", "-o", in, "--quiet"}).exit_code, 0);
  const std::string cmf = (d / "a.btfc").string(), pca = (d / "b.btfc").string(), lpca = (d / "c.btfc").string();
  auto r1 = btf({"compress", in, "--method", "cmf", "--clusters", "32", "-o", cmf, "--quiet"});
  ASSERT_EQ(r1.exit_code, 0) << r1.output;
  auto r2 = btf({"compress", in, "--method", "pca", "--components", "4", "-o", pca, "--quiet"});
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  auto r3 = btf({"compress", in, "--method", "lpca", "--clusters", "4", "--components", "2", "-o", lpca, "--quiet"});
  ASSERT_EQ(r3.exit_code, 0) << r3.output;
  auto ev = btf({"eval", in, cmf, pca, lpca, "--report", (d / "report").string()});
  ASSERT_EQ(ev.exit_code, 0) << ev.output;
  const auto j = nlohmann::json::parse(roadlux::testing::read_text_file((d / "report" / "report.json").string()));
  ASSERT_EQ(j.at("results").size(), 3u);
  for (const auto& r : j.at("results")) {
    for (const char* key : {"method", "bytes", "ratio_8bit", "rmse", "psnr_db", "compress_seconds", "decode_ns_per_sample"})
      EXPECT_TRUE(r.contains(key)) << key;
    EXPECT_GT(r.at("ratio_8bit").get<double>(), 1.0);
    EXPECT_GT(r.at("rmse").get<double>(), 0.0);
    EXPECT_EQ(r.at("bytes").get<uint64_t>(), fs::file_size(r.at("file").get<std::string>()));
  }
  EXPECT_EQ(j.at("results")[0].at("method"), "cmf");
  EXPECT_EQ(j.at("results")[1].at("method"), "pca");
  EXPECT_EQ(j.at("results")[2].at("method"), "lpca");
  for (const char* png : {"error_vs_ratio.png", "error_vs_compress_time.png", "error_vs_decode_time.png", "error_by_elevation.png"})
    EXPECT_GT(fs::file_size(d / "report" / png), 1000u) << png;
  // The CPU decoder gives one image.
  auto dec = btf({"decode", cmf, "--light", "19", "--view", "0", "-o", (d / "dec.exr").string()});
  ASSERT_EQ(dec.exit_code, 0) << dec.output;
  OIIO::ImageBuf img((d / "dec.exr").string());
  ASSERT_TRUE(img.read(0, 0, true, OIIO::TypeDesc::FLOAT));
  EXPECT_EQ(img.spec().width, 12);
  // A sweep over a few parameters, scored against a converged reference (the same material at
  // spp 4): every point carries the reference and the input's own noise that the plots draw.
  const std::string ref = (d / "dry4.btf").string();
  ASSERT_EQ(btf({"synth", "--material", "asphalt-dry", "--size", "12", "--sampling", "ubo2003", "--spp", "4", "-o", ref, "--quiet"}).exit_code, 0);
  auto sw = btf({"sweep", in, "--reference", ref, "--report", (d / "sweep").string(), "--quick"});
  ASSERT_EQ(sw.exit_code, 0) << sw.output;
  const auto js = nlohmann::json::parse(roadlux::testing::read_text_file((d / "sweep" / "report.json").string()));
  EXPECT_EQ(js.at("results").size(), 5u);
  for (const auto& r : js.at("results")) {
    EXPECT_EQ(r.at("reference"), ref);
    EXPECT_GT(r.at("rel_noise_floor").get<double>(), 0.0);
    EXPECT_GT(r.at("rel_rmse").get<double>(), 0.0);
  }
  EXPECT_GT(fs::file_size(d / "sweep" / "error_vs_ratio.png"), 1000u);
  // A damaged .btfc is refused with its name.
  fs::resize_file(cmf, fs::file_size(cmf) / 2);
  auto bad = btf({"decode", cmf, "--light", "0", "--view", "0", "-o", (d / "x.exr").string()});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("a.btfc"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("truncated"), std::string::npos) << bad.output;
}

namespace {
// The JSON objects a command printed one a line (bench btf-render --json).
std::vector<nlohmann::json> json_rows(const std::string& output) {
  std::vector<nlohmann::json> rows;
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty() && line[0] == '{') rows.push_back(nlohmann::json::parse(line));
  return rows;
}
}  // namespace

// bench btf-render --variants: per view, the Phong, textured Phong and BTF roads, each with its
// road pass, frame and shown frame (the frame and its tone map), and their ratios to the
// textured Phong of the same view; the shown frame takes longer than the frame.
TEST(BtfCliTest, BenchBtfRenderVariantsTimesTheShownFrame) {
  auto r = run_command({kRoadlux, "bench", "btf-render", "--variants", "--views", "day,night", "--size", "160x128", "--frames", "2",
                        "--rounds", "1", "--json"},
                       300s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<nlohmann::json> rows = json_rows(r.output);
  ASSERT_EQ(rows.size(), 6u) << r.output;  // 2 views x phong, phong-textured, btf
  for (const auto& row : rows) {
    for (const char* key : {"gpu_ms", "frame_ms", "shown_ms", "ratio_to_phong_textured", "frame_ratio_to_phong_textured",
                            "shown_ratio_to_phong_textured"})
      ASSERT_TRUE(row.contains(key) && row.at(key).is_number()) << key << " in " << row.dump();
    EXPECT_GT(row.at("gpu_ms").get<double>(), 0.0) << row.dump();
    EXPECT_GE(row.at("frame_ms").get<double>(), row.at("gpu_ms").get<double>()) << row.dump();
    EXPECT_GT(row.at("shown_ms").get<double>(), row.at("frame_ms").get<double>()) << row.dump();
    if (row.at("method") == "phong-textured") {
      EXPECT_DOUBLE_EQ(row.at("shown_ratio_to_phong_textured").get<double>(), 1.0);
    }
  }
}

// The contract of `roadlux bench btf-render --json`: rows of material, method, param, gpu_ms,
// rmse_cd_m2 and flip for the uncompressed BTF, cmf, PCA (per sample pair and factored) and both
// Phong roads, day and night;
// the reference's own error 0, every compressed row's above it, and the night's Phong roads
// further from the reference than any BTF row (by 50 times on the full run: docs/benchmarks.md).
// HDR-FLIP where .venv-flip has flip-evaluator (scripts/setup.sh), else null with the reason.
TEST(BtfCliTest, BenchBtfRenderErrorAgainstFrameTimeContract) {
  const fs::path d = dir_for("bench-render");
  auto r = run_command({kRoadlux, "bench", "btf-render", "--size", "160x128", "--frames", "1", "--quick", "--work", (d / "work").string(),
                        "--report", (d / "report").string(), "--json"},
                       300s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<nlohmann::json> rows = json_rows(r.output);
  ASSERT_EQ(rows.size(), 18u) << r.output;  // 9 methods (--quick) x 2 views
  std::map<std::string, double> rmse;
  for (const auto& row : rows) {
    for (const char* key : {"view", "material", "method", "param", "gpu_ms", "rmse_cd_m2", "flip", "rmse_level0_cd_m2", "bytes"})
      ASSERT_TRUE(row.contains(key)) << key << " in " << row.dump();
    EXPECT_GT(row.at("gpu_ms").get<double>(), 0.0) << row.dump();
    const std::string m = row.at("method").get<std::string>(), view = row.at("view").get<std::string>();
    const double e = row.at("rmse_cd_m2").get<double>();
    const std::string key = view + "/" + m + (row.at("param").is_null() ? "" : std::to_string(row.at("param").get<int>()));
    rmse[key] = e;
    if (m == "raw") {
      EXPECT_EQ(e, 0.0);
      EXPECT_EQ(row.at("rmse_level0_cd_m2").get<double>(), 0.0);
    } else {
      EXPECT_GT(e, 0.0) << key;
      EXPECT_TRUE(std::isfinite(e)) << key;
    }
    if (m == "cmf" || m == "pca" || m == "pca-factored") {
      EXPECT_GT(row.at("bytes").get<double>(), 1000.0) << key;
    }
    // The factored rows say so in the variant they drew; the per-pair ones do not.
    if (m.rfind("pca", 0) == 0) {
      EXPECT_EQ(row.at("variant").get<std::string>().find("BTF_FACTORED") != std::string::npos, m == "pca-factored") << key;
    }
    if (!row.at("flip").is_null()) {
      const double f = row.at("flip").get<double>();
      if (m == "raw") {
        EXPECT_EQ(f, 0.0);
      } else {
        EXPECT_GT(f, 0.0) << key;
      }
    } else {
      EXPECT_TRUE(row.contains("flip_note")) << "a row without FLIP says why: " << row.dump();
    }
  }
  const std::string night = "night, dry, low beams/";
  for (const char* btf_row : {"cmf16", "cmf256", "pca1", "pca4", "pca-factored1", "pca-factored4"})
    for (const char* phong : {"phong", "phong-textured"}) EXPECT_GT(rmse.at(night + phong), rmse.at(night + btf_row)) << phong << " vs " << btf_row;
  EXPECT_GT(fs::file_size(d / "report" / "btf-sweep.png"), 1000u);
  const auto doc = nlohmann::json::parse(roadlux::testing::read_text_file((d / "report" / "btf-sweep.json").string()));
  EXPECT_EQ(doc.at("rows").size(), 18u);
}

// `roadlux btf retro`: the marking's R_L at the given distances, falling from the standard's 30 m
// geometry towards the car (the beads' lobe narrows as the lamp and the eye part); a distance
// out of range is refused.
TEST(BtfCliTest, RetroPrintsTheMarkingsRlAtEachDistance) {
  auto r = run_command({kRoadlux, "btf", "retro", "--size", "32", "--spp", "2", "--distances", "30", "5"}, 120s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<double> rl;
  std::istringstream lines(r.output);
  for (std::string line; std::getline(lines, line);)
    if (const size_t at = line.find("marking-paint "); at != std::string::npos && line.find(" m (light") != std::string::npos)
      rl.push_back(std::stod(line.substr(at + 14)));
  ASSERT_EQ(rl.size(), 2u) << r.output;
  EXPECT_GT(rl[0], 2 * rl[1]) << r.output;
  auto bad = run_command({kRoadlux, "btf", "retro", "--distances", "0"}, 60s);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("--distances"), std::string::npos) << bad.output;
}
