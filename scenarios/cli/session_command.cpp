// roadlux session run SESSION.json --report DIR: a scripted headlight-assessment night drive.

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "roadlux/scenarios/session.hpp"
#include "roadlux/scenarios/session_cli.hpp"

namespace roadlux::scenarios {

void add_session_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("session", "Headlight-assessment sessions: lamp sets A and B on a scene's road, by stop and weather");
  cmd->require_subcommand(1);
  auto file = std::make_shared<std::string>();
  auto dir = std::make_shared<std::string>();
  auto quiet = std::make_shared<bool>(false);
  auto* run = cmd->add_subcommand("run", "Render and measure a session; write DIR/report.json, report.md, report.html");
  run->add_option("session", *file, "Session file (JSON; docs/formats.md#session-json)")->required()->check(CLI::ExistingFile);
  run->add_option("--report", *dir, "Folder for the report, frames and road illuminance")->required();
  run->add_flag("--quiet", *quiet, "No progress line");
  run->footer(
      "Per stop, weather variant and lamp set: the driver's view (frames/*.exr in cd/m2, *.png), the reach along the road\n"
      "edges at 5 and 1 lx (0.25 m high), the illuminance at an oncoming driver's eye (1.1 m) and its CIE 146 veil, the veil\n"
      "the oncoming lamps cause for the ego driver; per set the rendered road illuminance (road/*.exr in lx) against the\n"
      "photometric model. Needs OpenGL 4.5 (headless EGL). The same inputs give the same report.json.");
  run->callback([file, dir, quiet] {
    auto ses = load_session(*file);
    if (!ses) throw CLI::RuntimeError("roadlux session run: " + ses.message(), 2);
    const bool show = !*quiet && ::isatty(STDERR_FILENO);
    const auto t0 = std::chrono::steady_clock::now();
    auto out = run_session(*ses, *dir, [&](const SessionProgress& p) {
      if (show) std::fprintf(stderr, "\r\033[K  [%zu/%zu] %s", p.done + 1, p.total, p.what.c_str());
    });
    if (show) std::fprintf(stderr, "\r\033[K");
    if (!out) throw CLI::RuntimeError("roadlux session run: " + out.message(), 2);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fmt::print("{}: {} sets x {} variants x {} stops in {:.1f} s -> {}/report.html (report.json, report.md)\n", *file,
               ses->lamp_sets.size(), ses->variants.size(), ses->stops.size(), s, *dir);
  });
}

}  // namespace roadlux::scenarios
