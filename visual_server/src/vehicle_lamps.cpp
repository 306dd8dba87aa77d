#include "roadlux/visual_server/vehicle_lamps.hpp"

#include <atomic>

#include <fmt/format.h>

#include "roadlux/support/resources.hpp"

namespace roadlux::visual_server {

namespace hl = roadlux::headlamps;

namespace {
// Versions are unique across every VehicleLamps of the process, so that a renderer handed a
// different set (a new scene's) never mistakes it for the one it holds.
uint64_t next_version() {
  static std::atomic<uint64_t> counter{1};
  return counter.fetch_add(1) + 1;
}
}  // namespace

namespace {

// "roadlux:lamps/lampset-b.json" names a shipped file (a scene may use the shipped lamps
// without copying them beside itself); anything else is a path.
Result<std::string> lamp_set_path(const std::string& p) {
  constexpr std::string_view kShipped = "roadlux:";
  if (p.rfind(kShipped, 0) != 0) return p;
  auto found = support::find_resource(p.substr(kShipped.size()));
  if (!found) return found.error();
  return found->string();
}

}  // namespace

Result<VehicleLamps> VehicleLamps::load(const std::string& ego_path, const std::string& traffic_path) {
  auto ego_file = lamp_set_path(ego_path);
  if (!ego_file) return ego_file.error();
  auto traffic_file = lamp_set_path(traffic_path);
  if (!traffic_file) return traffic_file.error();
  auto ego = hl::load_lamp_set(*ego_file);
  if (!ego) return ego.error();
  auto traffic = hl::load_lamp_set(*traffic_file);
  if (!traffic) return traffic.error();
  return from_sets(std::move(*ego), std::move(*traffic));
}

Result<VehicleLamps> VehicleLamps::from_sets(hl::LampSet ego, hl::LampSet traffic) {
  VehicleLamps v;
  v.ego_ = std::move(ego);
  v.traffic_ = std::move(traffic);
  if (auto r = v.rebuild_layers(); !r) return r.error();
  return v;
}

Result<VehicleLamps> VehicleLamps::shipped() {
  auto path = support::find_resource("lamps/lampset-a.json");
  if (!path) return path.error();
  return load(path->string(), path->string());
}

Result<VehicleLamps> VehicleLamps::for_scene(const scenarios::SceneDescription& scene) {
  std::string ego = scene.ego_lamp_set, traffic = scene.traffic_lamp_set;
  if (ego.empty() || traffic.empty()) {
    auto shipped = support::find_resource("lamps/lampset-a.json");
    if (!shipped) return shipped.error();
    if (ego.empty()) ego = shipped->string();
    if (traffic.empty()) traffic = shipped->string();
  }
  return load(ego, traffic);
}

Result<std::map<std::string, VehicleLamps>> VehicleLamps::alternatives_for_scene(const scenarios::SceneDescription& scene) {
  std::map<std::string, VehicleLamps> out;
  std::string traffic = scene.traffic_lamp_set;
  if (traffic.empty()) {
    auto shipped = support::find_resource("lamps/lampset-a.json");
    if (!shipped) return shipped.error();
    traffic = shipped->string();
  }
  for (const auto& [tag, path] : scene.ego_lamp_sets) {
    auto l = load(path, traffic);
    if (!l) return make_error(fmt::format("ego_sets.{}: {}", tag, l.message()));
    out.emplace(tag, std::move(*l));
  }
  return out;
}

std::set<uint32_t> VehicleLamps::ego_units() const {
  std::set<uint32_t> units;
  for (const hl::MountedLamp& l : ego_.lamps) units.insert(static_cast<uint32_t>(l.unit));
  return units;
}

int VehicleLamps::layer_of(const hl::Photometry* p) const {
  for (size_t i = 0; i < photometries_.size(); ++i)
    if (photometries_[i].get() == p) return static_cast<int>(i);
  return -1;
}

Result<void> VehicleLamps::rebuild_layers() {
  std::vector<std::shared_ptr<const hl::Photometry>> layers;
  auto add = [&](const hl::LampSet& set) {
    for (const hl::MountedLamp& l : set.lamps) {
      bool known = false;
      for (const auto& p : layers) known = known || p == l.photometry;
      if (!known) layers.push_back(l.photometry);
    }
  };
  add(ego_);
  add(traffic_);
  if (layers.size() > kMaxPhotometries)
    return make_error(fmt::format("{} distinct photometries on the ego and traffic lamp sets; the renderer holds at most {}",
                                  layers.size(), kMaxPhotometries));
  photometries_ = std::move(layers);
  version_ = next_version();
  return {};
}

Result<std::string> VehicleLamps::replace_photometry(uint32_t unit, hl::BeamRole role,
                                                     std::shared_ptr<const hl::Photometry> photometry,
                                                     const std::optional<LampMounting>& mounting, bool traffic) {
  VehicleLamps next = *this;  // nothing changes on error
  hl::LampSet& set = traffic ? next.traffic_ : next.ego_;
  const char* whose = traffic ? "traffic " : "";
  int replaced = 0;
  for (hl::MountedLamp& l : set.lamps) {
    if (static_cast<uint32_t>(l.unit) != unit || l.role != role) continue;
    l.photometry = photometry;
    l.file = photometry->source;
    if (mounting) {
      l.position_m = mounting->position_m;
      l.yaw_deg = mounting->yaw_deg;
      l.pitch_deg = mounting->pitch_deg;
    }
    ++replaced;
  }
  if (replaced == 0) {
    if (!mounting)
      return make_error(fmt::format("{}unit {} has no {} beam lamp: give its mounting (vehicle_from_lamp) to add one", whose,
                                    unit, hl::role_name(role)));
    hl::MountedLamp l;
    int id = 0;
    for (const hl::MountedLamp& o : set.lamps) id = std::max(id, o.id + 1);
    l.id = id;
    l.name = fmt::format("uploaded unit {} {}", unit, hl::role_name(role));
    l.role = role;
    l.unit = static_cast<int>(unit);
    l.file = photometry->source;
    l.photometry = photometry;
    l.position_m = mounting->position_m;
    l.yaw_deg = mounting->yaw_deg;
    l.pitch_deg = mounting->pitch_deg;
    set.lamps.push_back(std::move(l));
  }
  if (auto r = next.rebuild_layers(); !r) return r.error();
  *this = std::move(next);
  return replaced ? fmt::format("{}unit {} {} beam: photometry replaced on {} lamp(s)", whose, unit, hl::role_name(role), replaced)
                  : fmt::format("{}unit {} {} beam: lamp added", whose, unit, hl::role_name(role));
}

}  // namespace roadlux::visual_server
