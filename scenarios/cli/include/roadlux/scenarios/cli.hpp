#pragma once
// The scenarios module's subcommands: `roadlux scenario info|repair`, `record`, `replay`.

namespace CLI {
class App;
}

namespace roadlux::scenarios {

void add_scenario_command(CLI::App& app);
// `roadlux record` and `roadlux replay`.
void add_record_replay_commands(CLI::App& app);

}  // namespace roadlux::scenarios
