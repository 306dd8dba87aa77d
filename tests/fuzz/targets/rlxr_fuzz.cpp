// libFuzzer: the recording reader (header, records, torn and corrupt tails) on bytes in
// memory, and the decoder on every record it accepts, as `scenario info` and replay do.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/scenarios/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = (roadlux::protocol::silence_protobuf_log(), true);
  (void)quiet;
  auto s = roadlux::scenarios::parse_recording(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.rlxr");
  if (!s) return 0;
  for (const auto& r : s->records) (void)roadlux::protocol::decode(r.bytes.data(), r.bytes.size(), roadlux::scenarios::kMaxRecordBytes);
  return 0;
}
