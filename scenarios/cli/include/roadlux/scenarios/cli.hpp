#pragma once
// The scenarios module's subcommands: `roadlux scenario info|repair`, `record`, `replay`.

#include <string>

#include "roadlux/scenarios/recording.hpp"
#include "roadlux/support/error.hpp"

namespace CLI {
class App;
}

namespace roadlux::scenarios {

void add_scenario_command(CLI::App& app);
// `roadlux record` and `roadlux replay`.
void add_record_replay_commands(CLI::App& app);

// `roadlux scenario import --osi|--esmini-csv`, under the `scenario` command.
void add_import_subcommand(CLI::App& scenario);

// Fills the header's scene name and hash from a scene file (nothing when the path is empty).
Result<void> name_scene(RecordingHeader& header, const std::string& scene_path);

}  // namespace roadlux::scenarios
