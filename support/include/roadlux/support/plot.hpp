#pragma once
// Plots belong to the command-line layer: libraries write data (JSON), and the CLI runs a
// shipped matplotlib script over it. Debian's python3-matplotlib belongs to /usr/bin/python3,
// which is preferred over whatever python3 comes first on PATH.

#include <string>
#include <string_view>
#include <vector>

#include "roadlux/support/error.hpp"

namespace roadlux::support {

// Runs share/roadlux/plots/<script> with `args`; waits for it. The error says what to install.
Result<void> run_plot_script(std::string_view script, const std::vector<std::string>& args);

// Runs argv[0] (looked up on PATH) with argv and waits for it: an error unless it exits 0,
// naming the program and its exit status. stdout_to_stderr: the child's output goes to our
// stderr (so that a --json caller's stdout holds only its JSON).
Result<void> run_command(const std::vector<std::string>& argv, bool stdout_to_stderr = false);

}  // namespace roadlux::support
