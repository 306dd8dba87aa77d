// libFuzzer: a lamp set's JSON, read from a folder that holds the shipped photometry files, so
// that accepted sets load real lamps and are evaluated.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <glm/vec3.hpp>

#include "roadlux/headlamps/lamp_set.hpp"

namespace fs = std::filesystem;

namespace {
fs::path folder() {
  const fs::path dir = fs::temp_directory_path() / ("roadlux-lamp-set-fuzz-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  // The shipped lamps' names, with the small Type A seed behind each (the shipped files are
  // 300 KB each and would take the fuzzer's time parsing them).
  for (const auto& e : fs::directory_iterator(ROADLUX_LAMPS_DIR))
    if (e.path().extension() == ".ies")
      fs::copy_file(ROADLUX_FUZZ_CORPUS "/ies/type-a.ies", dir / e.path().filename(), fs::copy_options::overwrite_existing);
  return dir;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fs::path dir = folder();
  const fs::path set = dir / "set.json";
  {
    std::ofstream f(set, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  auto s = roadlux::headlamps::load_lamp_set(set.string());
  if (s) (void)s->illuminance_lx(roadlux::headlamps::BeamRole::kLow, glm::dvec3(25, 0, 0), glm::dvec3(0, 0, 1));
  return 0;
}
