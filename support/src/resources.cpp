#include "roadlux/support/resources.hpp"

#include <cstdlib>

#include <fmt/format.h>

namespace roadlux::support {
namespace fs = std::filesystem;

fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::current_path(ec) : exe.parent_path();
}

std::vector<fs::path> resource_roots() {
  std::vector<fs::path> roots;
  if (const char* e = std::getenv("ROADLUX_DATA_DIR"); e && *e) roots.emplace_back(e);
  const fs::path exe = executable_dir();
  roots.push_back(exe / "share" / "roadlux");
  roots.push_back((exe.parent_path() / "share" / "roadlux").lexically_normal());
  return roots;
}

Result<fs::path> find_resource(std::string_view relative) {
  std::string looked;
  for (const fs::path& root : resource_roots()) {
    const fs::path p = root / relative;
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return p;
    looked += fmt::format("\n  {}", p.string());
  }
  return make_error(fmt::format("resource {} not found; looked in:{}\n(set ROADLUX_DATA_DIR to a folder that holds it, "
                                "or reinstall roadlux)",
                                relative, looked));
}

}  // namespace roadlux::support
