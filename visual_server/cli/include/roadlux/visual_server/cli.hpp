#pragma once
// The visual server module's subcommands: serve, demo, bench.

namespace CLI {
class App;
}

namespace roadlux::visual_server {

void add_serve_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_bench_command(CLI::App& app);

}  // namespace roadlux::visual_server
