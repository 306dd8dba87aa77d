// libFuzzer: the OSI trace import (framing, SensorView / GroundTruth parse, the mapping to a
// frame state and its validation). The first byte picks the message type: odd GroundTruth,
// even SensorView; the rest is the trace, opened as a file as `scenario import --osi` does.

#include <cstddef>
#include <cstdint>

#include "fuzz_file.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/scenarios/import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = (roadlux::protocol::silence_protobuf_log(), true);
  (void)quiet;
  static roadlux::fuzz::MemFile file;
  if (size < 1) return 0;
  roadlux::scenarios::ImportOptions options;
  options.osi_type = (data[0] & 1) ? roadlux::scenarios::OsiMessageType::kGroundTruth
                                   : roadlux::scenarios::OsiMessageType::kSensorView;
  const auto& path = file.set(data + 1, size - 1);
  (void)roadlux::scenarios::import_osi_trace(path, options, [](double, const roadlux::v1::FrameState&) -> roadlux::Result<void> {
    return {};
  });
  return 0;
}
