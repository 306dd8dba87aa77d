#pragma once
// Child processes for integration tests: start `roadlux` with arguments, wait with a timeout.

#include <chrono>
#include <string>
#include <vector>

#include <sys/types.h>

namespace roadlux::testing {

class Process {
 public:
  // Starts `args[0]` with stdout and stderr going to `log_path`.
  Process(const std::vector<std::string>& args, const std::string& log_path);
  ~Process();  // kills it if still running
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  bool running();
  // Exit code, or -1 on timeout (the process is left running), -2 when killed by a signal.
  int wait(std::chrono::milliseconds timeout);
  void kill_now();
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
};

struct CommandResult {
  int exit_code;
  std::string output;  // stdout and stderr together
};

// Runs a command to completion (or kills it after the timeout, exit_code -1).
CommandResult run_command(const std::vector<std::string>& args, std::chrono::milliseconds timeout);

std::string read_text_file(const std::string& path);

}  // namespace roadlux::testing
