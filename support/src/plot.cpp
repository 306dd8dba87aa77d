#include "roadlux/support/plot.hpp"

#include <cerrno>
#include <filesystem>

#include <spawn.h>
#include <sys/wait.h>

#include <fmt/format.h>

#include "roadlux/support/resources.hpp"

extern char** environ;

namespace roadlux::support {

Result<void> run_plot_script(std::string_view script, const std::vector<std::string>& args) {
  auto path = find_resource(fmt::format("plots/{}", script));
  if (!path) return path.error();
  std::error_code ec;
  const std::string python = std::filesystem::exists("/usr/bin/python3", ec) ? "/usr/bin/python3" : "python3";
  std::vector<std::string> all{python, path->string()};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    return make_error(fmt::format("cannot run {} for the plots (apt-get install python3-matplotlib)", python));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return make_error(fmt::format("waiting for {} failed", script));
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return make_error(fmt::format("{} failed (exit {}); is python3-matplotlib installed? (apt-get install python3-matplotlib)",
                                  path->string(), WIFEXITED(status) ? WEXITSTATUS(status) : -1));
  return {};
}

}  // namespace roadlux::support
