#pragma once
// The shipped lamp set a (ego and traffic) from the source tree, loaded once for the tests.

#include <gtest/gtest.h>

#include "roadlux/visual_server/vehicle_lamps.hpp"

namespace roadlux::testing {

inline const visual_server::VehicleLamps& shipped_lamps() {
  static const visual_server::VehicleLamps kLamps = [] {
    auto l = visual_server::VehicleLamps::load(ROADLUX_LAMPS_DIR "/lampset-a.json", ROADLUX_LAMPS_DIR "/lampset-a.json");
    EXPECT_TRUE(l) << l.message();
    return l ? *l : visual_server::VehicleLamps{};
  }();
  return kLamps;
}

}  // namespace roadlux::testing
