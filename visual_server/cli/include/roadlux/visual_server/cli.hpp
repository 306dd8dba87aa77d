#pragma once
// The visual server module's subcommands: serve, demo, bench.

namespace CLI {
class App;
}

namespace roadlux::visual_server {

void add_serve_command(CLI::App& app);
void add_demo_command(CLI::App& app);
// `bench latency` and `bench frame`, added under `bench`.
void add_bench_commands(CLI::App& bench);
// `bench btf-render`.
void add_btf_render_bench(CLI::App& bench);

}  // namespace roadlux::visual_server
