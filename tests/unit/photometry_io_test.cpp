// IES and EULUMDAT readers and writers: versions, TILT, symmetries, Latin-1, errors.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>

#include "photometry_test_util.hpp"
#include "roadlux/headlamps/generate.hpp"
#include "roadlux/headlamps/photometry_io.hpp"

using namespace roadlux::headlamps;
using roadlux::testing::ies_text;
using roadlux::testing::IesSpec;
using roadlux::testing::range;
constexpr double kDeg = std::numbers::pi / 180.0;

namespace {
IesSpec small_c() {
  IesSpec s;
  s.type = 1;
  s.v = range(0, 90, 10);
  s.h = range(0, 90, 30);
  s.cd = [](double c, double g) { return 1000 - 5 * g + c; };
  return s;
}
std::string error_of(const std::string& text) {
  auto p = parse_ies(text, "lamp.ies");
  EXPECT_FALSE(p) << "parsed although it should not";
  return p.message();
}
std::string ldt_error_of(const std::string& text) {
  auto p = parse_eulumdat(text, "lamp.ldt");
  EXPECT_FALSE(p) << "parsed although it should not";
  return p.message();
}
}  // namespace

TEST(IesReaderTest, ReadsEveryVersionLine) {
  for (const auto& [header, version] : std::vector<std::pair<std::string, std::string>>{
           {"", "LM-63-1986"}, {"IESNA91", "LM-63-1991"}, {"IESNA:LM-63-1995", "LM-63-1995"},
           {"IESNA:LM-63-2002", "LM-63-2002"}, {"IES:LM-63-2019", "LM-63-2019"}}) {
    IesSpec s = small_c();
    s.header = header;
    if (header.empty()) s.keywords = {"A 1986 file starts with free label lines", "like this one"};
    auto p = parse_ies(ies_text(s), "lamp.ies");
    ASSERT_TRUE(p) << header << ": " << p.message();
    EXPECT_EQ(p->format_version, version);
    EXPECT_EQ(p->intensity_at_angles(30, 20), 1000 - 100 + 30);
  }
}

TEST(IesReaderTest, AppliesMultiplierBallastAndOldBallastLampFactor) {
  IesSpec s = small_c();
  s.multiplier = 2.0;
  s.ballast = 0.5;
  s.factor2 = 0.8;  // ballast-lamp photometric factor in 1995, ignored ("future use") in 2002
  auto p2002 = parse_ies(ies_text(s), "a.ies");
  ASSERT_TRUE(p2002) << p2002.message();
  EXPECT_DOUBLE_EQ(p2002->intensity_at_angles(0, 0), 1000.0);
  s.header = "IESNA:LM-63-1995";
  auto p1995 = parse_ies(ies_text(s), "a.ies");
  ASSERT_TRUE(p1995) << p1995.message();
  EXPECT_DOUBLE_EQ(p1995->intensity_at_angles(0, 0), 800.0);
}

TEST(IesReaderTest, TiltIncludeAndTiltFile) {
  IesSpec s = small_c();
  s.tilt = "TILT=INCLUDE";
  s.tilt_block = "1\n3\n-10 0 10\n0.9 0.5 0.9";  // factor at 0 deg: 0.5
  auto p = parse_ies(ies_text(s), "t.ies");
  ASSERT_TRUE(p) << p.message();
  EXPECT_DOUBLE_EQ(p->intensity_at_angles(0, 0), 500.0);
  EXPECT_EQ(p->tilt, "INCLUDE");

  const auto dir = std::filesystem::temp_directory_path() / ("roadlux-tilt-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "lamp.tlt") << "2\n2\n0 90\n0.25 1\n";
  s.tilt = "TILT=lamp.tlt";
  s.tilt_block.clear();
  auto q = parse_ies(ies_text(s), "t.ies", dir.string());
  ASSERT_TRUE(q) << q.message();
  EXPECT_DOUBLE_EQ(q->intensity_at_angles(0, 0), 250.0);
  s.tilt = "TILT=missing.tlt";
  auto r = parse_ies(ies_text(s), "t.ies", dir.string());
  EXPECT_FALSE(r);
  EXPECT_NE(r.message().find("TILT file"), std::string::npos) << r.message();
  // Only beside the IES file: no path may reach another file of the machine.
  for (const char* bad : {"TILT=/etc/passwd", "TILT=../lamp.tlt", "TILT=sub/lamp.tlt", "TILT=.."}) {
    s.tilt = bad;
    auto b = parse_ies(ies_text(s), "t.ies", dir.string());
    EXPECT_FALSE(b) << bad;
    EXPECT_NE(b.message().find("only a file beside the IES file"), std::string::npos) << b.message();
  }
  std::filesystem::remove_all(dir);
}

TEST(IesReaderTest, NumbersMayWrapAnywhereAndCommasSeparate) {
  IesSpec s = small_c();
  s.per_line = 1;
  auto one = parse_ies(ies_text(s), "a.ies");
  ASSERT_TRUE(one) << one.message();
  s.per_line = 1000;
  std::string text = ies_text(s);
  auto all = parse_ies(text, "a.ies");
  ASSERT_TRUE(all) << all.message();
  EXPECT_EQ(one->candela, all->candela);
  // Comma-separated lists occur in the wild.
  const size_t data = text.find("TILT=NONE\n") + 10;
  std::string commas = text.substr(0, data);
  for (size_t i = data; i < text.size(); ++i) commas += (text[i] == ' ') ? ',' : text[i];
  auto c = parse_ies(commas, "a.ies");
  ASSERT_TRUE(c) << c.message();
  EXPECT_EQ(c->candela, all->candela);
  // CRLF line ends.
  std::string crlf;
  for (char ch : text) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  const auto from_crlf = parse_ies(crlf, "a.ies");
  EXPECT_TRUE(from_crlf) << from_crlf.message();
}

TEST(IesReaderTest, Latin1KeywordsBecomeUtf8AndAbsolutePhotometryHasNoLumens) {
  IesSpec s = small_c();
  s.keywords = {"[MANUFAC] Lumi\xE8re d'\xE9t\xE9"};  // Latin-1
  auto p = parse_ies(ies_text(s), "a.ies");
  ASSERT_TRUE(p) << p.message();
  ASSERT_EQ(p->keywords.size(), 1u);
  EXPECT_EQ(p->keywords[0].second, "Lumi\xC3\xA8re d'\xC3\xA9t\xC3\xA9");
  EXPECT_FALSE(p->file_lumens());
  s.lumens = 1200;
  EXPECT_EQ(*parse_ies(ies_text(s), "a.ies")->file_lumens(), 1200.0);
}

TEST(IesReaderTest, MalformedFilesNameFileLineAndWhatWasExpected) {
  IesSpec s = small_c();
  std::string good = ies_text(s);
  // One vertical angle too few in the header count: the next angle breaks the order.
  std::string wrong_count = good;
  wrong_count.replace(wrong_count.find("1 -1 1 10 4 1"), 13, "1 -1 1 11 4 1");
  const std::string m1 = error_of(wrong_count);
  EXPECT_NE(m1.find("lamp.ies:"), std::string::npos) << m1;
  EXPECT_NE(m1.find("vertical angles must increase"), std::string::npos) << m1;
  EXPECT_NE(m1.find("10 found"), std::string::npos) << m1;
  // Missing TILT line.
  std::string no_tilt = good;
  no_tilt.erase(no_tilt.find("TILT=NONE\n"), 10);
  EXPECT_NE(error_of(no_tilt).find("no TILT= line"), std::string::npos);
  // A negative candela value, with its line.
  IesSpec neg = small_c();
  neg.cd = [](double c, double g) { return (c == 60 && g == 30) ? -4.0 : 100.0; };
  const std::string m3 = error_of(ies_text(neg));
  EXPECT_NE(m3.find("must not be negative, found -4"), std::string::npos) << m3;
  EXPECT_NE(m3.find("horizontal angle 60, vertical angle 30"), std::string::npos) << m3;
  EXPECT_EQ(m3.rfind("lamp.ies:", 0), 0u) << m3;
  // Truncated: the last numbers are gone.
  std::string truncated = good.substr(0, good.size() - 12);
  const std::string m4 = error_of(truncated);
  EXPECT_NE(m4.find("expected 40 candela values"), std::string::npos) << m4;
  EXPECT_NE(m4.find("the file ends"), std::string::npos) << m4;
  // Not a number.
  std::string word = good;
  word.replace(word.rfind("1000"), 4, "l000");
  EXPECT_NE(error_of(word).find("found \"l000\""), std::string::npos);
  // Type 4 does not exist.
  std::string type4 = good;
  type4.replace(type4.find("1 -1 1 10 4 1"), 13, "1 -1 1 10 4 4");
  EXPECT_NE(error_of(type4).find("photometric type"), std::string::npos);
  // Extra numbers after the data.
  EXPECT_NE(error_of(good + "7\n").find("unexpected \"7\""), std::string::npos);
  EXPECT_NE(error_of("").find("empty file"), std::string::npos);
}

TEST(IesWriterTest, GeneratedLampsRoundTripBitExactly) {
  for (const Photometry& g : {generate_low_beam(), generate_high_beam()}) {
    const std::string text = write_ies(g);
    auto back = parse_ies(text, "gen.ies");
    ASSERT_TRUE(back) << back.message();
    EXPECT_EQ(back->candela, g.candela);
    EXPECT_EQ(back->horizontal_deg, g.horizontal_deg);
    EXPECT_EQ(back->vertical_deg, g.vertical_deg);
    EXPECT_EQ(write_ies(*back), text);
  }
}

TEST(IesWriterTest, ShippedLampsAreWhatTheGeneratorWrites) {
  // headlamps/lamps/*.ies are generated; regenerate with `roadlux lamp generate` if this fails.
  for (const auto& [file, ph] : std::vector<std::pair<std::string, Photometry>>{
           {"low-beam.ies", generate_low_beam()},
           {"high-beam.ies", generate_high_beam()},
           {"low-beam-wide.ies", generate_low_beam({.peak_cd = 14000, .spread = 1.3})}}) {
    std::ifstream f(std::string(ROADLUX_LAMPS_DIR) + "/" + file, std::ios::binary);
    ASSERT_TRUE(f) << file;
    const std::string shipped((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    EXPECT_EQ(shipped, write_ies(ph)) << file;
  }
}

TEST(EulumdatTest, AnLdtAndAnIesOfTheSameLampAgree) {
  std::mt19937 rng(9);
  struct Case {
    HorizontalSymmetry sym;
    std::vector<double> h;
    std::function<double(double, double)> f;
  };
  const std::vector<Case> cases = {
      {HorizontalSymmetry::kNone, range(0, 345, 15), [](double c, double g) { return 200 + 100 * std::cos(c * kDeg) + g; }},
      {HorizontalSymmetry::kRotational, {0}, [](double, double g) { return 300 - g; }},
      {HorizontalSymmetry::kBilateral, range(0, 180, 15), [](double c, double g) { return 200 + 80 * std::cos(c * kDeg) + g; }},
      {HorizontalSymmetry::kBilateral90, range(90, 270, 15), [](double c, double g) { return 200 + 80 * std::sin(c * kDeg) + g; }},
      {HorizontalSymmetry::kQuadrant, range(0, 90, 15), [](double c, double g) { return 200 + 80 * std::cos(2 * c * kDeg) + g; }},
  };
  for (const auto& cs : cases) {
    IesSpec s;
    s.type = 1, s.v = range(0, 180, 5), s.h = cs.h, s.cd = cs.f;
    auto ies = parse_ies(ies_text(s), "same.ies");
    ASSERT_TRUE(ies) << ies.message();
    ASSERT_EQ(ies->symmetry, cs.sym);
    const double flux = 2500;  // lm of the lamp set: cd/klm * 2.5
    auto ldt = parse_eulumdat(write_eulumdat(*ies, flux), "same.ldt");
    ASSERT_TRUE(ldt) << ldt.message();
    EXPECT_EQ(ldt->symmetry, cs.sym);
    EXPECT_DOUBLE_EQ(*ldt->file_lumens(), flux);
    for (int k = 0; k < 2000; ++k) {
      std::normal_distribution<double> n;
      const glm::dvec3 d = glm::normalize(glm::dvec3(n(rng), n(rng), n(rng)));
      EXPECT_NEAR(ldt->intensity(d), ies->intensity(d), 1e-9 * (1 + ies->intensity(d)));
    }
  }
}

TEST(EulumdatTest, DecimalCommasAndErrors) {
  IesSpec s;
  s.type = 1, s.v = range(0, 90, 10), s.h = range(0, 345, 15), s.cd = [](double, double g) { return 100.5 - g; };
  auto ies = parse_ies(ies_text(s), "x.ies");
  ASSERT_TRUE(ies);
  std::string ldt = write_eulumdat(*ies, 1000);
  std::string commas;
  for (char ch : ldt) commas += ch == '.' ? ',' : ch;
  auto p = parse_eulumdat(commas, "c.ldt");
  ASSERT_TRUE(p) << p.message();
  EXPECT_DOUBLE_EQ(p->intensity_at_angles(0, 0), 100.5);
  // Truncated intensities.
  const std::string m = ldt_error_of(ldt.substr(0, ldt.size() - 30));
  EXPECT_NE(m.find("lamp.ldt:"), std::string::npos) << m;
  EXPECT_NE(m.find("luminous intensities"), std::string::npos) << m;
  // Isym 7 does not exist (line 3).
  std::string bad = ldt;
  bad.replace(bad.find("\r\n0\r\n") + 2, 1, "7");
  const std::string m2 = ldt_error_of(bad);
  EXPECT_NE(m2.find("lamp.ldt:3: expected the symmetry indicator"), std::string::npos) << m2;
  EXPECT_NE(ldt_error_of("only a line\n").find("the file ends"), std::string::npos);
}
