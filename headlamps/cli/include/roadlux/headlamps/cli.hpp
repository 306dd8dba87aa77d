#pragma once
// The headlamps module's subcommand: `roadlux lamp info|intensity|illuminance|assess|generate|texture`.

namespace CLI {
class App;
}

#include "roadlux/headlamps/assessment.hpp"

namespace roadlux::headlamps {
void add_lamp_command(CLI::App& app);
// `lamp assess --rendered` draws with the visual server's renderer, which the executable
// registers here (headlamps/ does not depend on it).
void set_isolux_renderer(RenderIsolux render);
// `bench lamp` (cli/lamp_bench.cpp), added under `bench`.
void add_lamp_bench_commands(CLI::App& bench);
}
