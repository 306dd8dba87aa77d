// roadlux scenario: look at and mend recordings (.rlxr).

#include <algorithm>
#include <cstdio>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/scenarios/cli.hpp"
#include "roadlux/scenarios/recording.hpp"

namespace roadlux::scenarios {
namespace {

namespace pr = roadlux::protocol;

// What `scenario info` reports: counts by kind, seq range, duration, the tail.
nlohmann::json describe(const std::string& path, const RecordingScan& s) {
  uint64_t states = 0, requests = 0, undecodable = 0, first_seq = 0, last_seq = 0;
  bool any = false;
  for (const Record& r : s.records) {
    auto d = pr::decode(r.bytes.data(), r.bytes.size(), kMaxRecordBytes);
    if (!d) {
      ++undecodable;
      continue;
    }
    if (d->body_case() == v1::Envelope::kState) {
      ++states;
      if (!any) first_seq = d->seq();
      last_seq = d->seq();
      any = true;
    } else if (d->body_case() == v1::Envelope::kRequest) {
      ++requests;
    } else {
      ++undecodable;
    }
  }
  double t0 = s.records.empty() ? 0 : s.records.front().sim_time_s, t1 = t0;
  for (const Record& r : s.records) {
    t0 = std::min(t0, r.sim_time_s);
    t1 = std::max(t1, r.sim_time_s);
  }
  nlohmann::json j = {{"file", path},
                      {"records", s.records.size()},
                      {"states", states},
                      {"control_requests", requests},
                      {"undecodable", undecodable},
                      {"duration_s", t1 - t0},
                      {"first_sim_time_s", t0},
                      {"first_seq", first_seq},
                      {"last_seq", last_seq},
                      {"crc_ok", !s.torn_tail},
                      {"torn_tail", s.torn_tail},
                      {"bytes", s.file_bytes},
                      {"scene", s.header.scene_name},
                      {"scene_hash", s.header.scene_hash},
                      {"protocol", s.header.protocol},
                      {"created_utc", s.header.created_utc},
                      {"tool", s.header.tool}};
  if (s.torn_tail)
    j["tail"] = {{"offset", s.tail_offset}, {"record", s.tail_record}, {"problem", s.tail_problem},
                 {"bytes", s.file_bytes - s.good_bytes}};
  return j;
}

}  // namespace

void add_scenario_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("scenario", "Recordings of drives (.rlxr): look at them, mend a torn tail, import OSI and esmini drives");
  cmd->require_subcommand(1);
  add_import_subcommand(*cmd);

  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto* info = cmd->add_subcommand("info", "Records, duration, seq range, checksum state and tail of a recording");
  info->add_option("file", *path, "Recording (.rlxr)")->required();
  info->add_flag("--json", *json, "One JSON object: records, duration_s, first_seq, last_seq, crc_ok, torn_tail, ...");
  info->callback([path, json] {
    auto s = read_recording(*path, true);
    if (!s) throw CLI::RuntimeError("roadlux scenario info: " + s.message(), 2);
    const nlohmann::json j = describe(*path, *s);
    if (*json) {
      fmt::print("{}\n", j.dump(2));
    } else {
      fmt::print("{}: {} records ({} states, {} control requests), {:.3f} s of simulation, seq {}..{}, scene {}\n", *path,
                 j["records"].get<uint64_t>(), j["states"].get<uint64_t>(), j["control_requests"].get<uint64_t>(),
                 j["duration_s"].get<double>(), j["first_seq"].get<uint64_t>(), j["last_seq"].get<uint64_t>(),
                 s->header.scene_name.empty() ? "(not recorded)" : s->header.scene_name);
      if (s->torn_tail)
        fmt::print("  tail: record {} at offset {}: {}; {} bytes after the last good record (roadlux scenario repair {} cuts "
                   "them)\n", s->tail_record, s->tail_offset, s->tail_problem, s->file_bytes - s->good_bytes, *path);
    }
    if (s->torn_tail) throw CLI::RuntimeError(1);  // readable, but not whole
  });

  auto rpath = std::make_shared<std::string>();
  auto* repair = cmd->add_subcommand("repair", "Cut a torn or corrupt tail off a recording (every record before it stays)");
  repair->add_option("file", *rpath, "Recording (.rlxr), changed in place")->required();
  repair->callback([rpath] {
    auto cut = repair_recording(*rpath);
    if (!cut) throw CLI::RuntimeError("roadlux scenario repair: " + cut.message(), 2);
    if (*cut == 0) fmt::print("{}: whole, nothing to cut\n", *rpath);
    else fmt::print("{}: cut {} bytes of torn tail\n", *rpath, *cut);
  });
}

}  // namespace roadlux::scenarios
