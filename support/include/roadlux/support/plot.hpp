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

}  // namespace roadlux::support
