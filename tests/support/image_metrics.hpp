#pragma once
// Measures on rendered frames shared by the GL and integration tests.

#include <cmath>
#include <vector>

namespace roadlux::testing {

// Mean column of grey (asphalt, shoulder, paint: R ~ G ~ B) pixels in rows [y0, y1) of a
// linear RGB image, top row first; grass (G >> R, B) and sky (B >> R) are left out. -1 if none.
inline double grey_column(const std::vector<float>& rgb, int width, int y0, int y1) {
  double sx = 0, sw = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < width; ++x) {
      const float* p = &rgb[(static_cast<size_t>(y) * width + x) * 3];
      const bool grey = std::abs(p[0] - p[1]) < 0.05f * p[1] && p[2] > 0.9f * p[1] && p[2] < 1.1f * p[1];
      if (grey) sx += x, sw += 1;
    }
  return sw > 0 ? sx / sw : -1.0;
}

}  // namespace roadlux::testing
