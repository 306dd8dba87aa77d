#pragma once
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

namespace roadlux::visual_server {

// Parses "WxH" into width and height, with a message that says what was expected.
inline void parse_size(const std::string& text, int* w, int* h) {
  int a = 0, b = 0;
  char x = 0;
  if (std::sscanf(text.c_str(), "%d%c%d", &a, &x, &b) != 3 || (x != 'x' && x != 'X') || a < 16 || b < 16 || a > 16384 ||
      b > 16384)
    throw CLI::ValidationError("--size", fmt::format("expected WIDTHxHEIGHT between 16 and 16384, e.g. 640x480, got {}", text));
  *w = a;
  *h = b;
}

}  // namespace roadlux::visual_server
