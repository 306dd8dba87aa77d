// roadlux scenario import: an OSI trace or an esmini CSV log into a recording (.rlxr) that
// `roadlux replay` plays to a server.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/state_json.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/scenarios/cli.hpp"
#include "roadlux/scenarios/drive_spec.hpp"
#include "roadlux/scenarios/import.hpp"
#include "roadlux/scenarios/recording.hpp"
#include "roadlux/support/read_file.hpp"

namespace roadlux::scenarios {
namespace {

namespace pr = roadlux::protocol;

struct ImportArgs {
  std::string osi, esmini, scene, out, state_template, osi_type, ego, traffic_lamps = "on";
  std::vector<double> offset;
  bool json = false, quiet = false;
};

int run_import(const ImportArgs& a) {
  const std::string what = !a.osi.empty() ? "--osi" : "--esmini-csv";
  const std::string input = !a.osi.empty() ? a.osi : a.esmini;
  const auto fail = [](const std::string& m, int code = 2) { return CLI::RuntimeError("roadlux scenario import: " + m, code); };

  ImportOptions opt;
  if (!a.state_template.empty()) {
    auto text = support::read_regular_file(a.state_template, 1u << 20, "state template");
    if (!text) throw fail(text.message());
    auto st = pr::state_from_json(*text, a.state_template);
    if (!st) throw fail(st.message());
    opt.base = *st;
  }
  if (!a.offset.empty()) {
    if (a.offset.size() != 3) throw fail("--offset takes X,Y,Z (three numbers, m)");
    opt.offset_m = {a.offset[0], a.offset[1], a.offset[2]};
  }
  if (a.osi_type == "sv") opt.osi_type = OsiMessageType::kSensorView;
  else if (a.osi_type == "gt") opt.osi_type = OsiMessageType::kGroundTruth;
  opt.ego_name = a.ego;
  opt.esmini_traffic_lamps_on = a.traffic_lamps == "on";

  RecordingHeader header;
  header.tool = "roadlux scenario import " + what + " " + std::filesystem::path(input).filename().string();
  if (auto s = name_scene(header, a.scene); !s) throw fail(s.message());

  // Written under a temporary name and renamed when whole: an import that fails leaves no
  // half recording under the name asked for.
  const std::string tmp = fmt::format("{}.tmp{}", a.out, ::getpid());
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  auto writer = RecordingWriter::create(tmp, header);
  if (!writer) throw fail(writer.message());
  const bool show_progress = !a.quiet && ::isatty(STDERR_FILENO);
  auto last_shown = std::chrono::steady_clock::now();
  uint64_t seq = 0;
  const StateSink sink = [&](double t, const v1::FrameState& state) -> Result<void> {
    v1::Envelope env = pr::make_envelope(++seq, t);
    *env.mutable_state() = state;
    if (auto w = (*writer)->append(t, pr::encode(env)); !w) return w;
    const auto now = std::chrono::steady_clock::now();
    if (show_progress && now - last_shown > std::chrono::milliseconds(250)) {
      last_shown = now;
      std::fprintf(stderr, "\r  %llu states, %.1f s of simulation, %.1f MB", static_cast<unsigned long long>(seq), t,
                   static_cast<double>((*writer)->bytes()) / 1e6);
    }
    return {};
  };
  auto summary = !a.osi.empty() ? import_osi_trace(a.osi, opt, sink) : import_esmini_csv(a.esmini, opt, sink);
  if (show_progress) std::fprintf(stderr, "\r\033[K");
  if (!summary) {
    writer->reset();
    std::filesystem::remove(tmp, ec);
    throw fail(summary.message());
  }
  if (auto s = (*writer)->sync(); !s) {
    std::filesystem::remove(tmp, ec);
    throw fail(s.message());
  }
  const uint64_t bytes = (*writer)->bytes();
  writer->reset();
  std::filesystem::rename(tmp, a.out, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw fail(fmt::format("cannot rename {} to {}: {}", tmp, a.out, ec.message()));
  }

  nlohmann::json notes = nlohmann::json::array();
  for (const auto& [text, count] : summary->notes) notes.push_back({{"note", text}, {"count", count}});
  nlohmann::json j = {{"input", input},          {"source", summary->source},
                      {"output", a.out},         {"messages", summary->messages},
                      {"states", summary->states}, {"first_sim_time_s", summary->first_time_s},
                      {"last_sim_time_s", summary->last_time_s}, {"bytes", bytes},
                      {"notes", notes},          {"truncated", summary->truncated}};
  if (summary->truncated) j["fault"] = {{"offset", summary->fault_offset}, {"problem", summary->fault}};
  if (a.json) {
    fmt::print("{}\n", j.dump(2));
  } else {
    fmt::print("{}: {} -> {}: {} states, {:.3f} .. {:.3f} s\n", input, summary->source, a.out, summary->states,
               summary->first_time_s, summary->last_time_s);
    for (const auto& [text, count] : summary->notes) fmt::print("  note ({}x): {}\n", count, text);
  }
  if (summary->truncated) {
    std::fprintf(stderr, "roadlux scenario import: %s: stopped at offset %llu: %s; the %llu states before it are in %s\n",
                 input.c_str(), static_cast<unsigned long long>(summary->fault_offset), summary->fault.c_str(),
                 static_cast<unsigned long long>(summary->states), a.out.c_str());
    return 1;
  }
  return 0;
}

// roadlux scenario drive SPEC.json -o D.rlxr
int run_drive(const std::string& spec_path, const std::string& out) {
  const auto fail = [](const std::string& m) { return CLI::RuntimeError("roadlux scenario drive: " + m, 2); };
  auto spec = load_drive_spec(spec_path);
  if (!spec) throw fail(spec.message());
  RecordingHeader header;
  header.tool = "roadlux scenario drive " + std::filesystem::path(spec_path).filename().string();
  if (auto s = name_scene(header, spec->scene_path); !s) throw fail(s.message());
  const std::vector<TimedState> states = make_drive(*spec);
  // Every state must be one the server takes (the scene's lamp sets, the protocol's bounds).
  pr::ValidationContext ctx;
  ctx.known_lamp_ids = {0, 1};
  for (const auto& [tag, path] : spec->scene.ego_lamp_sets) ctx.ego_lamp_sets[tag] = {0, 1};
  const std::string tmp = fmt::format("{}.tmp{}", out, ::getpid());
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  auto writer = RecordingWriter::create(tmp, header);
  if (!writer) throw fail(writer.message());
  uint64_t seq = 0;
  for (const TimedState& ts : states) {
    auto problems = pr::validate_state(ts.state, ctx);
    if (!problems.empty()) {
      writer->reset();
      std::filesystem::remove(tmp, ec);
      throw fail(fmt::format("{}: the state at {:.3f} s is one roadlux refuses: {}", spec_path, ts.sim_time_s, pr::format_problems(problems)));
    }
    v1::Envelope env = pr::make_envelope(++seq, ts.sim_time_s);
    *env.mutable_state() = ts.state;
    if (auto w = (*writer)->append(ts.sim_time_s, pr::encode(env)); !w) {
      writer->reset();
      std::filesystem::remove(tmp, ec);
      throw fail(w.message());
    }
  }
  const uint64_t bytes = (*writer)->bytes();
  writer->reset();
  std::filesystem::rename(tmp, out, ec);
  if (ec) throw fail(fmt::format("cannot rename {} to {}: {}", tmp, out, ec.message()));
  fmt::print("{}: {} states, {:.2f} s at {:g} Hz on {} -> {} ({} bytes)\n", spec_path, states.size(),
             states.empty() ? 0.0 : states.back().sim_time_s, spec->rate_hz, spec->scene.name, out, bytes);
  return 0;
}

}  // namespace

void add_import_subcommand(CLI::App& scenario) {
  auto spec = std::make_shared<std::string>();
  auto dout = std::make_shared<std::string>();
  auto* drv = scenario.add_subcommand("drive", "Make a recording of a scripted drive (drive JSON: docs/formats.md#drive-json)");
  drv->add_option("spec", *spec, "Drive file (JSON)")->required()->check(CLI::ExistingFile);
  drv->add_option("-o,--output", *dout, "Recording to write (replaced when it exists)")->required();
  drv->callback([spec, dout] { run_drive(*spec, *dout); });

  auto a = std::make_shared<ImportArgs>();
  auto* imp = scenario.add_subcommand("import", "Turn an ASAM OSI trace or an esmini CSV log into a recording (.rlxr)");
  auto* osi = imp->add_option("--osi", a->osi, "ASAM OSI trace (.osi: SensorView or GroundTruth, OSI 3.x)")->check(CLI::ExistingFile);
  auto* csv = imp->add_option("--esmini-csv", a->esmini, "esmini CSV log (esmini --csv_logger)")->check(CLI::ExistingFile);
  osi->excludes(csv);
  imp->add_option("-o,--output", a->out, "Recording to write (replaced when it exists)")->required();
  imp->add_option("--scene", a->scene, "Scene file the drive belongs to, for the header's name and hash")->check(CLI::ExistingFile);
  imp->add_option("--template", a->state_template,
                  "Frame state (JSON, as roadlux send takes) for what the source does not carry: sun, weather, headlamps")
      ->check(CLI::ExistingFile);
  imp->add_option("--offset", a->offset, "X,Y,Z (m): the source frame's coordinates of the scene's origin, subtracted")
      ->delimiter(',')
      ->expected(3);
  imp->add_option("--osi-type", a->osi_type, "sv or gt, when the trace's name does not say (OSI names: ..._sv_..., ..._gt_...)")
      ->check(CLI::IsMember({"sv", "gt"}));
  imp->add_option("--ego", a->ego, "esmini: Entity_Name of the ego vehicle (default: entity #1)");
  imp->add_option("--traffic-lamps", a->traffic_lamps, "esmini: traffic lamps on or off (the log has no light state)")
      ->check(CLI::IsMember({"on", "off"}));
  imp->add_flag("--json", a->json, "Print the summary as JSON (states, times, notes, fault)");
  imp->add_flag("--quiet", a->quiet, "No progress line");
  imp->footer(
      "Conventions (docs/formats.md): source positions are taken in the scene's world frame (ENU) after --offset; OSI\n"
      "box centres become the ground point under the rear axle, OSI's counter-clockwise sun azimuth becomes clockwise\n"
      "from north, fog and precipitation classes become a representative visibility and rate. A torn or damaged tail\n"
      "keeps every state before it and exits 1 with its offset; a file that cannot be read at all exits 2.");
  imp->callback([a, osi, csv] {
    if (osi->count() + csv->count() != 1) throw CLI::RuntimeError("roadlux scenario import: give --osi or --esmini-csv", 2);
    const int rc = run_import(*a);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::scenarios
