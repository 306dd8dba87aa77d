// roadlux bench lamp: IES parse time of a 1 MB file against a bare number split, and an isolux
// grid against bare intensity lookups.

#include <algorithm>
#include <charconv>
#include <chrono>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/headlamps/assessment.hpp"
#include "roadlux/headlamps/cli.hpp"
#include "roadlux/headlamps/generate.hpp"
#include "roadlux/headlamps/photometry_io.hpp"

namespace roadlux::headlamps {
namespace {

using Clock = std::chrono::steady_clock;

int bench_lamp(bool json) {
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
    auto p = parse_ies(text, "bench.ies");
    if (!p) {
      fmt::print(stderr, "roadlux bench lamp: {}\n", p.message());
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

}  // namespace

void add_lamp_bench_commands(CLI::App& bench) {
  auto* lampb = bench.add_subcommand("lamp", "IES parse time (1 MB) and a 500x500 isolux grid with two lamps");
  lampb->fallthrough();
  lampb->callback([lampb] {
    if (int rc = bench_lamp(lampb->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::headlamps
