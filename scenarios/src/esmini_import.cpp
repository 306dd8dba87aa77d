// esmini CSV logs (esmini --csv_logger FILE) to frame states.
//
// The layout, as esmini's CSV_Logger writes it: banner lines ("esmini GIT REV: ...", "esmini
// GIT TAG: ...", "esmini GIT BRANCH: ...", "esmini BUILD VERSION: ...", "Scenario File Name:
// ...", "Number of Vehicles: N"), then a header row "Index [-] , TimeStamp [s] , #1 Entity_Name
// [-] , #1 Entity_ID [-] , ..." with a group of columns per entity ("#k Field [unit]"; older
// releases spell it Entitity_), then one row per time step, each value followed by ", ".
// Columns are found by name, so releases that add or reorder columns still read.

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/scenarios/import.hpp"
#include "roadlux/support/read_file.hpp"

namespace roadlux::scenarios {
namespace {

namespace pr = roadlux::protocol;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// The fields of a row; a trailing empty field (esmini ends every row with ", ") is dropped.
std::vector<std::string_view> split_row(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  for (size_t i = 0; i <= line.size(); ++i) {
    if (i == line.size() || line[i] == ',') {
      out.push_back(trim(line.substr(start, i - start)));
      start = i + 1;
    }
  }
  if (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

bool parse_double(std::string_view s, double& out) {
  // strtod on a bounded copy: from_chars for double is not in every libstdc++ we build with.
  if (s.empty() || s.size() > 64) return false;
  char buf[65];
  s.copy(buf, s.size());
  buf[s.size()] = '\0';
  char* end = nullptr;
  out = std::strtod(buf, &end);
  return end == buf + s.size() && std::isfinite(out);
}

// "#3 World_Position_X [m]" -> entity 3, key "World_Position_X"; "#1 lane_offset[m]" -> "lane_offset".
bool entity_column(std::string_view name, int& entity, std::string& key) {
  if (name.size() < 3 || name[0] != '#') return false;
  size_t i = 1;
  int k = 0;
  while (i < name.size() && name[i] >= '0' && name[i] <= '9') {
    k = k * 10 + (name[i] - '0');
    if (k > 1000000) return false;
    ++i;
  }
  if (i == 1 || i >= name.size() || name[i] != ' ') return false;
  std::string_view rest = trim(name.substr(i + 1));
  if (auto b = rest.find('['); b != std::string_view::npos) rest = trim(rest.substr(0, b));
  key = std::string(rest);
  if (key.rfind("Entitity_", 0) == 0) key = "Entity_" + key.substr(9);  // the spelling of older releases
  entity = k;
  return true;
}

struct EntityColumns {
  int name = -1, id = -1, x = -1, y = -1, z = -1, heading = -1, pitch = -1;
};

}  // namespace

Result<ImportSummary> import_esmini_csv(const std::string& path, const ImportOptions& options, const StateSink& sink) {
  if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".dat") == 0) {
    return make_error(path + ": an esmini .dat recording: its layout is esmini's internal packet structs, changed between "
                             "releases and not documented as a format; log the run with esmini --csv_logger and import "
                             "that");
  }
  auto text = support::read_regular_file(path, kMaxEsminiCsvBytes, "esmini CSV log");
  if (!text) return text.error();
  const std::string_view all(*text);

  ImportSummary summary;
  std::string build = "unknown release";
  size_t pos = 0, line_no = 0;
  std::vector<std::string_view> header;
  size_t header_line = 0;
  int declared_vehicles = -1;
  // Banner lines, then the header row.
  while (pos < all.size()) {
    size_t end = all.find('\n', pos);
    if (end == std::string_view::npos) end = all.size();
    const std::string_view line = trim(all.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    if (line.size() > kMaxEsminiLineBytes) {
      return make_error(fmt::format("{}:{}: a line of {} bytes (at most {})", path, line_no, line.size(), kMaxEsminiLineBytes));
    }
    if (line.rfind("Index", 0) == 0) {
      header = split_row(line);
      header_line = line_no;
      break;
    }
    if (line.rfind("esmini GIT TAG:", 0) == 0) build = std::string(trim(line.substr(15)));
    if (line.rfind("Number of Vehicles:", 0) == 0) {
      double v = 0;
      // Only a count that can be one (the fuzzer's "1e58" was a float-to-int cast out of range).
      if (parse_double(trim(line.substr(19)), v) && v >= 0 && v <= 1e6) declared_vehicles = static_cast<int>(v);
    }
    if (line_no > 64) break;
  }
  if (header.empty()) {
    return make_error(fmt::format("{}: not an esmini CSV log: no header row (\"Index [-] , TimeStamp [s] , #1 Entity_Name [-] "
                                  ", ...\") in its first {} lines",
                                  path, line_no));
  }
  if (header.size() < 2 || header[1].rfind("TimeStamp", 0) != 0) {
    return make_error(fmt::format("{}:{}: the header's second column is \"{}\", expected \"TimeStamp [s]\"", path, header_line,
                                  header.size() > 1 ? std::string(header[1]) : std::string()));
  }

  // Which column holds what, per entity.
  std::vector<EntityColumns> entities;
  for (size_t c = 2; c < header.size(); ++c) {
    int k = 0;
    std::string key;
    if (!entity_column(header[c], k, key)) {
      return make_error(fmt::format("{}:{}: column {} (\"{}\") is not an entity column (\"#k Name [unit]\")", path, header_line,
                                    c + 1, std::string(header[c])));
    }
    if (k < 1 || k > pr::kMaxTrafficVehicles + 1) {
      return make_error(fmt::format("{}:{}: column \"{}\": entity #{} (at most {} entities: the ego and {} vehicles)", path,
                                    header_line, std::string(header[c]), k, pr::kMaxTrafficVehicles + 1,
                                    pr::kMaxTrafficVehicles));
    }
    if (static_cast<size_t>(k) > entities.size()) entities.resize(static_cast<size_t>(k));
    EntityColumns& e = entities[static_cast<size_t>(k - 1)];
    const int ci = static_cast<int>(c);
    if (key == "Entity_Name") e.name = ci;
    else if (key == "Entity_ID") e.id = ci;
    else if (key == "World_Position_X") e.x = ci;
    else if (key == "World_Position_Y") e.y = ci;
    else if (key == "World_Position_Z") e.z = ci;
    else if (key == "World_Heading_Angle") e.heading = ci;
    else if (key == "World_Pitch_Angle") e.pitch = ci;
  }
  if (entities.empty()) return make_error(fmt::format("{}:{}: the header names no entity", path, header_line));
  for (size_t k = 0; k < entities.size(); ++k) {
    const EntityColumns& e = entities[k];
    const char* missing = e.name < 0 ? "Entity_Name" : e.id < 0 ? "Entity_ID" : e.x < 0 ? "World_Position_X" : e.y < 0 ? "World_Position_Y"
                        : e.z < 0 ? "World_Position_Z" : e.heading < 0 ? "World_Heading_Angle" : nullptr;
    if (missing) return make_error(fmt::format("{}:{}: entity #{} has no {} column", path, header_line, k + 1, missing));
    if (e.pitch < 0) ++summary.notes["no World_Pitch_Angle column (an older esmini): pitch 0"];
  }
  if (declared_vehicles >= 0 && static_cast<size_t>(declared_vehicles) != entities.size()) {
    ++summary.notes[fmt::format("the banner says {} vehicles, the header has {} entity groups; the header is followed",
                                declared_vehicles, entities.size())];
  }
  ++summary.notes["esmini logs no roll: roll 0"];

  pr::ValidationContext ctx;
  ctx.known_lamp_ids.clear();
  for (uint32_t i = 0; i < static_cast<uint32_t>(pr::kMaxHeadlampUnits); ++i) ctx.known_lamp_ids.insert(i);

  int ego = -1;
  double previous_t = -INFINITY;
  v1::FrameState s;
  while (pos < all.size()) {
    size_t end = all.find('\n', pos);
    if (end == std::string_view::npos) end = all.size();
    const size_t line_offset = pos;
    const std::string_view line = trim(all.substr(pos, end - pos));
    const bool last_line = end >= all.size();
    pos = end + 1;
    ++line_no;
    if (line.empty()) continue;
    const auto fault = [&](std::string why) {
      summary.truncated = true;
      summary.fault_offset = line_offset;
      summary.fault = fmt::format("line {}: {}", line_no, why);
    };
    if (line.size() > kMaxEsminiLineBytes) {
      fault(fmt::format("{} bytes (at most {})", line.size(), kMaxEsminiLineBytes));
      break;
    }
    const auto row = split_row(line);
    if (row.size() != header.size()) {
      fault(fmt::format("{} values where the header has {} columns{}", row.size(), header.size(),
                        last_line ? " (a torn last line)" : ""));
      break;
    }
    const auto number = [&](int col, double& out) -> bool {
      if (parse_double(row[static_cast<size_t>(col)], out)) return true;
      fault(fmt::format("column \"{}\": \"{}\" is not a finite number", std::string(header[static_cast<size_t>(col)]),
                        std::string(row[static_cast<size_t>(col)])));
      return false;
    };
    double t = 0;
    if (!number(1, t)) break;
    if (t < previous_t) {
      fault(fmt::format("time {} s comes after {} s", t, previous_t));
      break;
    }
    previous_t = t;

    if (ego < 0) {
      if (options.ego_name.empty()) {
        ego = 0;
      } else {
        for (size_t k = 0; k < entities.size() && ego < 0; ++k) {
          if (row[static_cast<size_t>(entities[k].name)] == options.ego_name) ego = static_cast<int>(k);
        }
        if (ego < 0) {
          std::string names;
          for (const auto& e : entities) names += fmt::format("{}\"{}\"", names.empty() ? "" : ", ", std::string(row[static_cast<size_t>(e.name)]));
          return make_error(fmt::format("{}:{}: no entity is named \"{}\"; the log has {}", path, line_no, options.ego_name, names));
        }
      }
    }

    s = options.base;
    s.clear_traffic();
    bool ok = true;
    for (size_t k = 0; k < entities.size() && ok; ++k) {
      const EntityColumns& e = entities[k];
      double x = 0, y = 0, z = 0, h = 0, p = 0, id = 0;
      ok = number(e.x, x) && number(e.y, y) && number(e.z, z) && number(e.heading, h) && (e.pitch < 0 || number(e.pitch, p)) &&
           number(e.id, id);
      if (!ok) break;
      // Position: the rear-axle centre on the road, as roadlux's vehicle frame; heading
      // counter-clockwise from +x, pitch positive nose down: the conventions of pose.hpp.
      const glm::dvec3 at = glm::dvec3(x, y, z) - options.offset_m;
      if (static_cast<int>(k) == ego) {
        pr::set_pose(at, {h, p, 0.0}, s.mutable_ego_pose());
        continue;
      }
      if (id < 0 || id > 4294967295.0 || id != std::floor(id)) {
        fault(fmt::format("column \"{}\": id {} is not a 32-bit unsigned integer", std::string(header[static_cast<size_t>(e.id)]), id));
        ok = false;
        break;
      }
      auto* v = s.add_traffic();
      v->set_id(static_cast<uint32_t>(id));
      pr::set_pose(at, {h, p, 0.0}, v->mutable_pose());
      v->set_lamps_on(options.esmini_traffic_lamps_on);
    }
    if (!ok) break;
    auto problems = pr::validate_state(s, ctx);
    if (!problems.empty()) {
      fault("gives a state roadlux refuses: " + pr::format_problems(problems));
      break;
    }
    if (summary.states == 0) summary.first_time_s = t;
    summary.last_time_s = t;
    ++summary.states;
    ++summary.messages;
    if (auto w = sink(t, s); !w) return w.error();
  }
  if (summary.states == 0) {
    if (summary.truncated) return make_error(fmt::format("{}: {}", path, summary.fault));
    return make_error(fmt::format("{}: the log has a header but no rows", path));
  }
  summary.source = fmt::format("esmini CSV ({}, {} entities)", build, entities.size());
  return summary;
}

}  // namespace roadlux::scenarios
