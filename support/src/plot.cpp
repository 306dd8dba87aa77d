#include "roadlux/support/plot.hpp"

#include <cerrno>
#include <filesystem>

#include <spawn.h>
#include <sys/wait.h>

#include <fmt/format.h>

#include "roadlux/support/resources.hpp"

extern char** environ;

namespace roadlux::support {

Result<void> run_command(const std::vector<std::string>& args, bool stdout_to_stderr) {
  if (args.empty()) return make_error("run_command: no program");
  std::vector<std::string> all = args;
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (stdout_to_stderr) posix_spawn_file_actions_adddup2(&actions, 2, 1);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return make_error(fmt::format("cannot run {}", args[0]));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return make_error(fmt::format("waiting for {} failed", args[0]));
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return make_error(fmt::format("{} failed (exit {})", args.size() > 1 ? args[0] + " " + args[1] : args[0],
                                  WIFEXITED(status) ? WEXITSTATUS(status) : -1));
  return {};
}

Result<void> run_plot_script(std::string_view script, const std::vector<std::string>& args) {
  auto path = find_resource(fmt::format("plots/{}", script));
  if (!path) return path.error();
  std::error_code ec;
  const std::string python = std::filesystem::exists("/usr/bin/python3", ec) ? "/usr/bin/python3" : "python3";
  std::vector<std::string> all{python, path->string()};
  all.insert(all.end(), args.begin(), args.end());
  if (auto r = run_command(all); !r)
    return make_error(fmt::format("{}; is python3-matplotlib installed? (apt-get install python3-matplotlib)", r.message()));
  return {};
}

}  // namespace roadlux::support
