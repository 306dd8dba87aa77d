#pragma once
// Drives from the tools simulators already use, turned into frame states for a recording
// (`roadlux scenario import`). docs/formats.md states each source's conventions and how they map:
//
// - ASAM OSI traces (.osi): each message preceded by its 4-byte little-endian length, all
//   osi3.SensorView or all osi3.GroundTruth (OSI 3.x), read with the official definitions
//   (scenarios/osi/, compiled by protoc from OSI's own descriptors).
// - esmini CSV logs (--csv_logger): six banner lines, a header row, one row per time step with
//   31 columns per entity.
//
// Both stream: a message or row becomes a state and goes to the sink before the next is read,
// so a long trace needs no more memory than its largest message.

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include <glm/vec3.hpp>

#include "roadlux/support/error.hpp"
#include "roadlux/v1/state.pb.h"

namespace roadlux::scenarios {

inline constexpr uint32_t kMaxOsiMessageBytes = 64u << 20;  // one SensorView or GroundTruth
inline constexpr uint64_t kMaxEsminiCsvBytes = uint64_t(1) << 30;
inline constexpr size_t kMaxEsminiLineBytes = 4u << 20;  // 4097 entities of 31 columns fit

enum class OsiMessageType { kUnknown, kSensorView, kGroundTruth };

struct ImportOptions {
  // Everything a source does not carry (sun, weather, headlamps, eye point) comes from here; a
  // source's own value replaces the template's field by field.
  v1::FrameState base;
  // Subtracted from every source position: the source frame's coordinates of the scene's origin.
  glm::dvec3 offset_m{0.0};
  // OSI: taken from the file name (OSI trace naming: ..._sv_... or ..._gt_...) when kUnknown.
  OsiMessageType osi_type = OsiMessageType::kUnknown;
  // esmini: the entity that is the ego vehicle (its Entity_Name); empty: the first (#1).
  std::string ego_name;
  // esmini logs carry no light state: traffic lamps on or off throughout.
  bool esmini_traffic_lamps_on = true;
};

// What an import did, for its report. Notes are counted, not listed, so a long trace with the
// same gap in every message stays one line.
struct ImportSummary {
  std::string source;  // "OSI 3.8.0 SensorView", "esmini CSV (esmini v2.37.4)", ...
  uint64_t messages = 0;
  uint64_t states = 0;
  double first_time_s = 0, last_time_s = 0;
  std::map<std::string, uint64_t> notes;
  // A torn or damaged tail: everything before it was imported; where it starts and why.
  bool truncated = false;
  uint64_t fault_offset = 0;
  std::string fault;
};

// Receives each state with its simulation time, in order; an error stops the import.
using StateSink = std::function<Result<void>(double sim_time_s, const v1::FrameState& state)>;

Result<ImportSummary> import_osi_trace(const std::string& path, const ImportOptions& options, const StateSink& sink);
Result<ImportSummary> import_esmini_csv(const std::string& path, const ImportOptions& options, const StateSink& sink);

// The message type an OSI trace's name declares (its "_sv_" / "_gt_" field), or an error that
// says which type it declares instead, or that it declares none.
Result<OsiMessageType> osi_type_from_name(const std::string& path);

// OSI counts the sun's azimuth counter-clockwise from north (pi/2 = west); roadlux, as
// OpenSCENARIO, clockwise (pi/2 = east). Result in [0, 2 pi).
double osi_azimuth_to_roadlux(double osi_azimuth_rad);
// A representative value of OSI's fog and precipitation classes (docs/formats.md says which);
// nullopt: no fog (excellent visibility), or the class does not say (unknown, other).
std::optional<double> osi_fog_visibility_m(int osi_fog);
std::optional<double> osi_precipitation_mm_per_h(int osi_precipitation);

}  // namespace roadlux::scenarios
