// roadlux: one executable, a subcommand per task. Each module registers its own subcommands;
// this file only wires them.

#include <cstdio>
#include <string_view>

#include <CLI/CLI.hpp>

#include "roadlux/btf/cli.hpp"
#include "roadlux/headlamps/cli.hpp"
#include "roadlux/protocol/bench.hpp"
#include "roadlux/protocol/cli.hpp"
#include "roadlux/scenarios/cli.hpp"
#include "roadlux/scenarios/session_cli.hpp"
#include "roadlux/visual_server/cli.hpp"
#include "roadlux/visual_server/rendered_assessment.hpp"

int main(int argc, char** argv) {
  CLI::App app{"roadlux: visual module for driving simulators (BTF road materials, headlamps, fog)"};
  app.set_version_flag("--version", std::string("roadlux ") + ROADLUX_VERSION);
  app.require_subcommand(1);
  app.footer("Run `roadlux <command> --help` for the options of a command.");
  roadlux::visual_server::add_serve_command(app);
  roadlux::protocol::add_send_command(app);
  roadlux::protocol::add_ctl_command(app);
  roadlux::protocol::add_keygen_command(app);
  roadlux::scenarios::add_record_replay_commands(app);
  roadlux::scenarios::add_scenario_command(app);
  roadlux::scenarios::add_session_command(app);
  roadlux::btf::add_btf_command(app);
  roadlux::headlamps::add_lamp_command(app);
  roadlux::headlamps::set_isolux_renderer(roadlux::visual_server::render_isolux);
  roadlux::visual_server::add_demo_command(app);
  // `bench`: each module measures itself; the parent owns --json.
  auto* bench = app.add_subcommand("bench", "Measurements that print their figures (--json for machines)");
  bench->require_subcommand(1);
  bench->add_flag("--json")->description("Print one JSON object per measurement");
  roadlux::protocol::add_protocol_bench_commands(*bench);
  roadlux::headlamps::add_lamp_bench_commands(*bench);
  roadlux::btf::add_btf_bench_commands(*bench);
  roadlux::visual_server::add_bench_commands(*bench);
  roadlux::visual_server::add_btf_render_bench(*bench);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    // Commands throw RuntimeError(message, code) for errors a user must see; CLI11 itself
    // prints nothing for RuntimeError, and "Runtime error" is its text for a bare exit code.
    if (std::string_view(e.what()) != "Runtime error") std::fprintf(stderr, "%s\n", e.what());
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}
