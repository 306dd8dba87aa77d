#include "roadlux/protocol/state_json.hpp"

#include <google/protobuf/util/json_util.h>

namespace roadlux::protocol {

Result<v1::FrameState> state_from_json(const std::string& text, const std::string& source) {
  v1::FrameState state;
  google::protobuf::util::JsonParseOptions opts;
  opts.ignore_unknown_fields = false;  // a misspelt key is an error, not a silent default
  const auto status = google::protobuf::util::JsonStringToMessage(text, &state, opts);
  if (!status.ok()) return make_error(source + ": not a roadlux.v1.FrameState in JSON: " + std::string(status.message()));
  return state;
}

std::string state_to_json(const v1::FrameState& state) {
  std::string out;
  google::protobuf::util::JsonPrintOptions opts;
  opts.add_whitespace = true;
  opts.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(state, &out, opts);
  return out;
}

}  // namespace roadlux::protocol
