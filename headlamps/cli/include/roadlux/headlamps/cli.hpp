#pragma once
// The headlamps module's subcommand: `roadlux lamp info|intensity|illuminance|assess|generate|texture`.

namespace CLI {
class App;
}

namespace roadlux::headlamps {
void add_lamp_command(CLI::App& app);
}
