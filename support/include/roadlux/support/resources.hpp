#pragma once
// Installed resources (shipped lamps, scenes, test tables, plot scripts) are looked up beside
// the executable, never through source paths compiled in, so an installed roadlux works with
// the source tree gone. The build tree has the same layout: the build copies every resource
// into build/share/roadlux (cmake/RoadluxResources.cmake), and `cmake --install` puts them in
// PREFIX/share/roadlux.

#include <filesystem>
#include <string_view>
#include <vector>

#include "roadlux/support/error.hpp"

namespace roadlux::support {

// The folder of the running executable (/proc/self/exe).
std::filesystem::path executable_dir();

// The folders searched, in order: $ROADLUX_DATA_DIR when set, <exe dir>/share/roadlux,
// <exe dir>/../share/roadlux.
std::vector<std::filesystem::path> resource_roots();

// The path of `relative` (e.g. "headlamps/unece_r112_class_b_passing_beam.json") in the first
// root that has it; the error names every place looked in and the variable that overrides them.
Result<std::filesystem::path> find_resource(std::string_view relative);

}  // namespace roadlux::support
