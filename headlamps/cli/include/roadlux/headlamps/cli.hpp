#pragma once
// The headlamps module's subcommand: `roadlux lamp info|intensity|illuminance|assess|generate|texture`.

namespace CLI {
class App;
}

namespace roadlux::headlamps {
void add_lamp_command(CLI::App& app);
// `bench lamp` (cli/lamp_bench.cpp), added under `bench`.
void add_lamp_bench_commands(CLI::App& bench);
}
