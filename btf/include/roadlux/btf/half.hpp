#pragma once
// IEEE 754 binary16 conversion (round to nearest even), for the half-float BTF payload.

#include <cstdint>

namespace roadlux::btf {

uint16_t float_to_half(float f);
float half_to_float(uint16_t h);
inline constexpr float kHalfMax = 65504.0f;

}  // namespace roadlux::btf
