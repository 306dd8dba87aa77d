// libFuzzer: the esmini CSV import (banner, header columns by name, rows, the mapping to frame
// states and their validation), on a file as `scenario import --esmini-csv` reads it.

#include <cstddef>
#include <cstdint>

#include "fuzz_file.hpp"
#include "roadlux/scenarios/import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static roadlux::fuzz::MemFile file;
  const auto& path = file.set(data, size);
  (void)roadlux::scenarios::import_esmini_csv(path, {}, [](double, const roadlux::v1::FrameState&) -> roadlux::Result<void> {
    return {};
  });
  return 0;
}
