#pragma once
// FrameState <-> JSON in the standard proto3 JSON mapping (field names as in the .proto).

#include <optional>
#include <string>

#include "roadlux/support/error.hpp"
#include "roadlux/v1/state.pb.h"

namespace roadlux::protocol {

// `source` names the origin (a file name) in the error message.
Result<v1::FrameState> state_from_json(const std::string& text, const std::string& source);
std::string state_to_json(const v1::FrameState& state);

}  // namespace roadlux::protocol
