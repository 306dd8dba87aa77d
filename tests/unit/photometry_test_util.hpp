#pragma once
// Builds IES LM-63 text from grids, for reader tests.

#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace roadlux::testing {

struct IesSpec {
  std::string header = "IESNA:LM-63-2002";
  std::vector<std::string> keywords{"[TEST] unit", "[MANUFAC] roadlux tests"};
  std::string tilt = "TILT=NONE";
  std::string tilt_block;  // numbers after TILT=INCLUDE
  int type = 1;            // 1 C, 2 B, 3 A
  double lumens = -1, multiplier = 1, ballast = 1, factor2 = 1;
  std::vector<double> v, h;
  std::function<double(double h, double v)> cd;
  int per_line = 7;  // numbers per line, to exercise wrapping
};

inline std::vector<double> range(double a, double b, double step) {
  std::vector<double> out;
  for (int i = 0; a + i * step <= b + 1e-9; ++i) out.push_back(a + i * step);
  return out;
}

inline std::string ies_text(const IesSpec& s) {
  std::string t;
  if (!s.header.empty()) t += s.header + "\n";
  for (const auto& k : s.keywords) t += k + "\n";
  t += s.tilt + "\n";
  if (!s.tilt_block.empty()) t += s.tilt_block + "\n";
  t += fmt::format("1 {} {} {} {} {} 2 0.1 0.1 0.05\n{} {} 20\n", s.lumens, s.multiplier, s.v.size(), s.h.size(), s.type,
                   s.ballast, s.factor2);
  auto put = [&](const std::vector<double>& xs) {
    for (size_t i = 0; i < xs.size(); ++i) t += fmt::format("{:.17g}{}", xs[i], (i + 1) % s.per_line == 0 || i + 1 == xs.size() ? "\n" : " ");
  };
  put(s.v);
  put(s.h);
  for (double hh : s.h) {
    std::vector<double> row;
    for (double vv : s.v) row.push_back(s.cd(hh, vv));
    put(row);
  }
  return t;
}

}  // namespace roadlux::testing
