// libFuzzer: one message as the server receives it, on either socket: decode, validate, and for
// a valid state the CPU step to the renderer's inputs.

#include <cstddef>
#include <cstdint>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "roadlux/visual_server/vehicle_lamps.hpp"

namespace pr = roadlux::protocol;
namespace vs = roadlux::visual_server;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const roadlux::scenarios::SceneDescription scene = [] {
    pr::silence_protobuf_log();
    return roadlux::scenarios::builtin_scene();
  }();
  static const vs::VehicleLamps lamps = [] {
    auto l = vs::VehicleLamps::for_scene(scene);
    if (!l) __builtin_trap();
    return *l;
  }();
  auto d = pr::decode(data, size, pr::kMaxStateMessageBytes);
  if (!d) return 0;
  pr::ValidationContext ctx;
  ctx.known_lamp_ids = lamps.ego_units();
  const auto problems = pr::validate_envelope(*d, ctx);
  (void)pr::format_problems(problems);
  if (problems.empty() && d->body_case() == roadlux::v1::Envelope::kState)
    (void)vs::frame_inputs_from_state(d->state(), scene, lamps, 64, 48);
  return 0;
}
