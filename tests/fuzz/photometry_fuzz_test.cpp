// Mutation fuzzing of both photometry readers: corrupted, truncated and spliced files must give
// an error with a message, or a lamp that is whole (counts consistent, values finite and not
// negative), never a crash. Deterministic (fixed seeds), so a failure reproduces.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <glm/geometric.hpp>

#include "../unit/photometry_test_util.hpp"
#include "roadlux/headlamps/photometry_io.hpp"

using namespace roadlux::headlamps;
using roadlux::testing::ies_text;
using roadlux::testing::IesSpec;
using roadlux::testing::range;

namespace {

std::string mutate(std::string s, std::mt19937& rng) {
  static const char* tokens[] = {"-1", "0", "1e309", "nan", "inf", "99999999", "-0", "1,5", "TILT=INCLUDE", "\n", " ", "[X]",
                                 "3", "360", "-90", "\xff\xfe", "1e-320"};
  const int n = 1 + static_cast<int>(rng() % 4);
  for (int k = 0; k < n && !s.empty(); ++k) {
    const size_t pos = rng() % s.size();
    switch (rng() % 6) {
      case 0: s[pos] = static_cast<char>(rng()); break;                         // flip a byte
      case 1: s.erase(pos, 1 + rng() % 40); break;                              // delete a run
      case 2: s.insert(pos, s.substr(rng() % s.size(), 1 + rng() % 40)); break;  // splice a copy
      case 3: s.insert(pos, tokens[rng() % std::size(tokens)]); break;          // a nasty token
      case 4: s.resize(pos); break;                                              // truncate
      case 5: {                                                                  // change a digit
        const size_t d = s.find_first_of("0123456789", pos);
        if (d != std::string::npos) s[d] = static_cast<char>('0' + rng() % 10);
        break;
      }
    }
  }
  return s;
}

void check_whole(const Photometry& p, std::mt19937& rng) {
  ASSERT_FALSE(p.vertical_deg.empty());
  ASSERT_FALSE(p.horizontal_deg.empty());
  ASSERT_EQ(p.candela.size(), p.nv() * p.nh());
  for (size_t i = 1; i < p.nv(); ++i) ASSERT_LT(p.vertical_deg[i - 1], p.vertical_deg[i]);
  for (size_t i = 1; i < p.nh(); ++i) ASSERT_LT(p.horizontal_deg[i - 1], p.horizontal_deg[i]);
  for (double c : p.candela) {
    ASSERT_TRUE(std::isfinite(c));
    ASSERT_GE(c, 0.0);
  }
  std::normal_distribution<double> nd;
  for (int k = 0; k < 20; ++k) {
    const double v = p.intensity(glm::normalize(glm::dvec3(nd(rng), nd(rng), nd(rng)) + glm::dvec3(1e-9)));
    ASSERT_TRUE(std::isfinite(v));
    ASSERT_GE(v, 0.0);
  }
  if (p.nv() * p.nh() < 5000) {
    ASSERT_TRUE(std::isfinite(luminous_flux_lm(p)));
  }
}

std::vector<std::string> seeds() {
  IesSpec a;
  a.type = 3, a.h = range(-20, 20, 2), a.v = range(-10, 10, 1);
  a.cd = [](double h, double v) { return 1000 + 10 * h - 3 * v; };
  IesSpec c;
  c.type = 1, c.h = range(0, 90, 15), c.v = range(0, 90, 5), c.tilt = "TILT=INCLUDE", c.tilt_block = "1 2 0 90 1 0.5";
  c.cd = [](double h, double v) { return 500 + h + v; };
  const Photometry pc = *parse_ies(ies_text(c), "seed.ies");
  IesSpec full = c;
  full.h = range(0, 345, 15), full.tilt = "TILT=NONE", full.tilt_block.clear();
  const Photometry pf = *parse_ies(ies_text(full), "seed.ies");
  return {ies_text(a), ies_text(c), write_eulumdat(pf, 1000), write_eulumdat(pc, 1000)};
}

}  // namespace

TEST(PhotometryFuzzTest, MutatedFilesGiveAnErrorOrAWholeLamp) {
  std::mt19937 rng(20261212);
  int accepted = 0, rejected = 0;
  const auto seed_files = seeds();
  for (const std::string& seed : seed_files) {
    for (int i = 0; i < 8000; ++i) {
      const std::string input = mutate(seed, rng);
      for (int reader = 0; reader < 2; ++reader) {
        auto p = reader == 0 ? parse_ies(input, "fuzz.ies") : parse_eulumdat(input, "fuzz.ldt");
        if (p) {
          ++accepted;
          check_whole(*p, rng);
          if (::testing::Test::HasFatalFailure()) {
            FAIL() << "accepted a broken lamp from input:\n" << input;
          }
        } else {
          ++rejected;
          ASSERT_FALSE(p.message().empty());
          ASSERT_EQ(p.message().rfind(reader == 0 ? "fuzz.ies" : "fuzz.ldt", 0), 0u) << p.message();
        }
      }
    }
  }
  // Both outcomes occur: mutations that keep a file valid, and ones that break it.
  EXPECT_GT(accepted, 100);
  EXPECT_GT(rejected, 1000);
  RecordProperty("accepted", accepted);
  RecordProperty("rejected", rejected);
}
