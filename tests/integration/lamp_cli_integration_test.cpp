// `roadlux lamp ...` as a user runs it: the contract commands and their outputs.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "../support/process.hpp"
#include "../unit/photometry_test_util.hpp"
#include "roadlux/headlamps/photometry_io.hpp"

namespace fs = std::filesystem;
using roadlux::testing::run_command;
using namespace std::chrono_literals;

namespace {
const std::string kRoadlux = ROADLUX_EXE;
const std::string kLamps = ROADLUX_LAMPS_DIR;

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("roadlux-lamp-" + name + "-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

roadlux::testing::CommandResult lamp(std::vector<std::string> args) {
  args.insert(args.begin(), {kRoadlux, "lamp"});
  return run_command(args, 120s);
}

double number_of(const std::string& out) { return std::stod(out); }
}  // namespace

TEST(LampCliTest, GenerateInfoAndIntensity) {
  const fs::path dir = temp_dir("info");
  const std::string ies = (dir / "low.ies").string();
  auto gen = lamp({"generate", "low-beam", "-o", ies});
  ASSERT_EQ(gen.exit_code, 0) << gen.output;
  auto info = lamp({"info", ies, "--json"});
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const auto j = nlohmann::json::parse(info.output);
  EXPECT_EQ(j.at("format"), "IES");
  EXPECT_EQ(j.at("photometric_type"), "A");
  EXPECT_EQ(j.at("num_horizontal"), 189);
  EXPECT_EQ(j.at("num_vertical"), 288);
  EXPECT_GT(j.at("max_cd").get<double>(), 20000.0);
  EXPECT_GT(j.at("flux_lm").get<double>(), 500.0);
  EXPECT_TRUE(j.at("file_lumens").is_null());  // absolute photometry
  auto p = roadlux::headlamps::load_photometry(ies);
  ASSERT_TRUE(p) << p.message();
  auto at = lamp({"intensity", ies, "--at", "1.15,-0.57"});
  ASSERT_EQ(at.exit_code, 0) << at.output;
  EXPECT_NEAR(number_of(at.output), p->intensity_at_angles(1.15, -0.57), 1e-5 * p->intensity_at_angles(1.15, -0.57));

  // The same lamp as EULUMDAT (Type C) through the same command.
  roadlux::testing::IesSpec c;
  c.type = 1, c.v = roadlux::testing::range(0, 180, 5), c.h = roadlux::testing::range(0, 345, 15), c.lumens = 1000;
  c.cd = [](double, double g) { return 100 + g; };
  auto pc = roadlux::headlamps::parse_ies(roadlux::testing::ies_text(c), "c.ies");
  ASSERT_TRUE(pc) << pc.message();
  std::ofstream(dir / "c.ldt") << roadlux::headlamps::write_eulumdat(*pc, 1000);
  auto ldt = lamp({"info", (dir / "c.ldt").string(), "--json"});
  ASSERT_EQ(ldt.exit_code, 0) << ldt.output;
  const auto jl = nlohmann::json::parse(ldt.output);
  EXPECT_EQ(jl.at("format"), "EULUMDAT");
  EXPECT_EQ(jl.at("photometric_type"), "C");
  EXPECT_DOUBLE_EQ(jl.at("file_lumens").get<double>(), 1000.0);
}

TEST(LampCliTest, IlluminanceFollowsTheInverseSquareAndCosineLaws) {
  const fs::path dir = temp_dir("lux");
  roadlux::testing::IesSpec iso;
  iso.type = 1, iso.v = roadlux::testing::range(0, 180, 10), iso.h = {0};
  iso.cd = [](double, double) { return 1000.0; };
  const std::string f = (dir / "iso.ies").string();
  std::ofstream(f) << roadlux::testing::ies_text(iso);
  auto e1 = lamp({"illuminance", f, "--mount", "0,0,0.65,0,0", "--at", "10,0,0.65"});
  ASSERT_EQ(e1.exit_code, 0) << e1.output;
  EXPECT_NEAR(number_of(e1.output), 1000.0 / 100.0, 1e-4);
  auto e2 = lamp({"illuminance", f, "--mount", "0,0,0.65,0,0", "--at", "10,0,0", "--normal", "0,0,1"});
  ASSERT_EQ(e2.exit_code, 0) << e2.output;
  const double d2 = 100 + 0.65 * 0.65;
  EXPECT_NEAR(number_of(e2.output), 1000.0 * (0.65 / std::sqrt(d2)) / d2, 1e-6);
}

TEST(LampCliTest, AssessWritesReportAndPlotsAndCompares) {
  const fs::path dir = temp_dir("assess");
  const std::string a = std::string(ROADLUX_LAMPS_DIR) + "/lampset-a.json";
  const std::string b = std::string(ROADLUX_LAMPS_DIR) + "/lampset-b.json";
  auto r = lamp({"assess", a, "--report", (dir / "one").string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(roadlux::testing::read_text_file((dir / "one" / "report.json").string()));
  EXPECT_TRUE(j.at("unece").at("pass").get<bool>());
  EXPECT_GT(j.at("range_m").at("5_lx").at("right_edge_m").get<double>(), 30.0);
  EXPECT_EQ(j.at("oncoming_eye_lx").size(), 8u);
  for (const char* png : {"isolux.png", "screen.png", "report.md"})
    EXPECT_GT(fs::file_size(dir / "one" / png), 1000u) << png;
  auto c = lamp({"assess", a, "--compare", b, "--report", (dir / "two").string()});
  ASSERT_EQ(c.exit_code, 0) << c.output;
  const auto jc = nlohmann::json::parse(roadlux::testing::read_text_file((dir / "two" / "report.json").string()));
  EXPECT_TRUE(jc.contains("a") && jc.contains("b"));
  for (const char* png : {"isolux_A.png", "isolux_B.png", "isolux_difference.png", "screen_A.png", "screen_B.png"})
    EXPECT_GT(fs::file_size(dir / "two" / png), 1000u) << png;
}

TEST(LampCliTest, RenderedAssessmentAgreesWithTheCpuModel) {
  // The contract: `lamp assess SET.json --rendered --report DIR`; the renderer's road
  // illuminance within 2 % of the CPU model where E >= 1 lx (measured: p95 9e-4).
  const fs::path dir = temp_dir("rendered");
  const std::string a = std::string(ROADLUX_LAMPS_DIR) + "/lampset-a.json";
  auto r = lamp({"assess", a, "--rendered", "--report", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(roadlux::testing::read_text_file((dir / "report.json").string()));
  const auto& rendered = j.at("rendered");
  EXPECT_GT(rendered.at("nodes").get<size_t>(), 1000u);
  EXPECT_LT(rendered.at("rel_diff_p95").get<double>(), 0.02);
  EXPECT_LT(rendered.at("max_abs_diff_lx").get<double>(), 1.0);
  EXPECT_GT(fs::file_size(dir / "rendered_lx.exr"), 1000u);
  for (const char* png : {"isolux_rendered.png", "isolux_rendered_minus_cpu.png"})
    EXPECT_GT(fs::file_size(dir / png), 1000u) << png;
}

TEST(LampCliTest, BadFilesGiveTheFileAndLine) {
  const fs::path dir = temp_dir("bad");
  std::ofstream(dir / "bad.ies") << "IESNA:LM-63-2002\n[TEST] x\nTILT=NONE\n1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n100 -5 20\n";
  auto r = lamp({"info", (dir / "bad.ies").string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bad.ies:8: candela values must not be negative"), std::string::npos) << r.output;
}

// session run: two lamp sets, two weather variants, one stop with an oncoming car. The report's
// three files exist, the HTML carries every picture, B - A is B minus A, and a second run gives
// the same report.json byte for byte.
TEST(LampCliIntegrationTest, SessionRunReportsAndRepeats) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("roadlux-session-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path ses = dir / "s.json";
  std::ofstream(ses) << R"({"name": "t", "scene": ")" << ROADLUX_SCENES_DIR << R"(/country-road.json",
    "lamp_sets": {"A": ")" << kLamps << R"(/lampset-a.json", "B": ")" << kLamps << R"(/lampset-b.json"},
    "variants": [{"name": "dry"}, {"name": "fog", "fog_visibility_m": 120}],
    "stops": [{"s_m": 100, "oncoming_m": 60}], "frame": {"width": 160, "height": 96}})";
  std::string first;
  for (int run = 0; run < 2; ++run) {
    const fs::path out = dir / ("r" + std::to_string(run));
    auto r = run_command({kRoadlux, "session", "run", ses.string(), "--report", out.string()}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    for (const char* f : {"report.json", "report.md", "report.html", "frames/A_fog_s100.exr", "frames/B_dry_s100.png", "road/B_lx.exr"})
      EXPECT_TRUE(fs::exists(out / f)) << f;
    const std::string json_text = roadlux::testing::read_text_file((out / "report.json").string());
    if (run == 0) first = json_text;
    else EXPECT_TRUE(json_text == first) << "a second run gave another report.json";
    const std::string html = roadlux::testing::read_text_file((out / "report.html").string());
    size_t images = 0;
    for (size_t at = html.find("data:image/png;base64,"); at != std::string::npos; at = html.find("data:image/png;base64,", at + 1)) ++images;
    EXPECT_EQ(images, 4u + 2u);  // 2 sets x 2 variants frames, 2 road illuminance pictures
    EXPECT_EQ(html.find("src='frames/"), std::string::npos);  // nothing outside the file
  }
  const auto j = nlohmann::json::parse(first);
  ASSERT_EQ(j["results"].size(), 2u);
  const auto& dry = j["results"][0];
  const double a = dry["sets"]["A"]["reach_m"]["5_lx"]["right_edge"], b = dry["sets"]["B"]["reach_m"]["5_lx"]["right_edge"];
  EXPECT_GT(a, 20.0);
  EXPECT_DOUBLE_EQ(dry["difference"]["B-A"]["reach_5_lx_right_edge_m"].get<double>(), b - a);
  // Fog shortens the reach and dims the oncoming driver's eye.
  const auto& fog = j["results"][1];
  EXPECT_LT(fog["sets"]["A"]["reach_m"]["1_lx"]["right_edge"].get<double>(), dry["sets"]["A"]["reach_m"]["1_lx"]["right_edge"].get<double>());
  EXPECT_LT(fog["sets"]["A"]["oncoming_eye_lx"].get<double>(), dry["sets"]["A"]["oncoming_eye_lx"].get<double>());
  // The rendered road illuminance agrees with the photometric model (lamp assess --rendered's bound).
  EXPECT_LT(j["road_lx"]["A"]["rendered_vs_model"]["rel_diff_p95"].get<double>(), 0.02);

  std::ofstream(dir / "bad.json") << R"({"name": "t", "scene": ")" << ROADLUX_SCENES_DIR
                                  << R"(/country-road.json", "lamp_sets": {"A": "x.json"}, "variants": [{"name": "d", "fog_visibility_m": 0}], "stops": [{"s_m": 1}]})";
  auto bad = run_command({kRoadlux, "session", "run", (dir / "bad.json").string(), "--report", (dir / "bad").string()}, 60s);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("variants[0].fog_visibility_m"), std::string::npos) << bad.output;
}
