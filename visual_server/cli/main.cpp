// roadlux: one executable, a subcommand per task. Each module registers its own subcommands;
// this file only wires them.

#include <CLI/CLI.hpp>

#include "roadlux/headlamps/cli.hpp"
#include "roadlux/protocol/cli.hpp"
#include "roadlux/visual_server/cli.hpp"

int main(int argc, char** argv) {
  CLI::App app{"roadlux: visual module for driving simulators (BTF road materials, headlamps, fog)"};
  app.set_version_flag("--version", std::string("roadlux ") + ROADLUX_VERSION);
  app.require_subcommand(1);
  app.footer("Run `roadlux <command> --help` for the options of a command.");
  roadlux::visual_server::add_serve_command(app);
  roadlux::protocol::add_send_command(app);
  roadlux::protocol::add_ctl_command(app);
  roadlux::headlamps::add_lamp_command(app);
  roadlux::visual_server::add_demo_command(app);
  roadlux::visual_server::add_bench_command(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
