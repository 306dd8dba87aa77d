#pragma once
// The lamps the renderer draws: the ego vehicle's lamp set (named by the scene, else the
// shipped lampset-a.json), the set every traffic vehicle carries (its low beams light the road
// and dazzle), and the distinct photometries among them, each one layer of the GPU intensity
// tables (headlamps/lamp_table.hpp). Pure CPU: the server owns one, the renderer uploads it.

#include <cstdint>
#include <memory>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "roadlux/headlamps/lamp_set.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/support/error.hpp"

namespace roadlux::visual_server {

// Distinct photometries the GPU holds at once (3.6 MB of float tables each; 30 MB on the GPU,
// where each texel holds the four nodes of its cell: at most 240 MB for all 8).
inline constexpr size_t kMaxPhotometries = 8;

// Where an uploaded lamp sits on the vehicle (UploadPhotometry.vehicle_from_lamp).
struct LampMounting {
  glm::dvec3 position_m{0.0};
  double yaw_deg = 0, pitch_deg = 0;  // positive left, positive down
};

class VehicleLamps {
 public:
  // Both sets from files (errors name the file and key). Photometries shared between lamps
  // (same file) are one layer.
  static Result<VehicleLamps> load(const std::string& ego_set_path, const std::string& traffic_set_path);
  // From sets already loaded.
  static Result<VehicleLamps> from_sets(headlamps::LampSet ego, headlamps::LampSet traffic);
  // The shipped lampset-a.json for both, found through support::find_resource.
  static Result<VehicleLamps> shipped();
  // The sets a scene names (SceneDescription::ego_lamp_set, traffic_lamp_set), the shipped
  // one for each it leaves empty.
  static Result<VehicleLamps> for_scene(const scenarios::SceneDescription& scene);
  // The scene's alternative ego sets (lamps.ego_sets), by tag, each with the scene's traffic set.
  static Result<std::map<std::string, VehicleLamps>> alternatives_for_scene(const scenarios::SceneDescription& scene);

  const headlamps::LampSet& ego() const { return ego_; }
  const headlamps::LampSet& traffic() const { return traffic_; }
  // Headlamp unit ids a frame state may name (Headlamp.id).
  std::set<uint32_t> ego_units() const;
  // Table layers, in order; a lamp's layer is the index of its photometry here.
  const std::vector<std::shared_ptr<const headlamps::Photometry>>& photometries() const { return photometries_; }
  int layer_of(const headlamps::Photometry* p) const;
  // Changes whenever a photometry changes, and differs between any two sets of the process
  // (the renderer re-uploads its tables when it sees a new one).
  uint64_t version() const { return version_; }

  // upload_photometry: the lamps of `unit` with `role` get this photometry (and the mounting,
  // when given); a unit without such a lamp gets a new one, which needs a mounting. Nothing
  // changes on error. Returns what was done, for the reply.
  // With traffic = true the same on the set every traffic vehicle carries.
  Result<std::string> replace_photometry(uint32_t unit, headlamps::BeamRole role,
                                         std::shared_ptr<const headlamps::Photometry> photometry,
                                         const std::optional<LampMounting>& mounting, bool traffic = false);

 private:
  Result<void> rebuild_layers();
  headlamps::LampSet ego_, traffic_;
  std::vector<std::shared_ptr<const headlamps::Photometry>> photometries_;
  uint64_t version_ = 0;
};

}  // namespace roadlux::visual_server
