#pragma once
// The BTF module's subcommand: `roadlux btf synth|info|slice|sheet|import|rectify`.

namespace CLI {
class App;
}

namespace roadlux::btf {
void add_btf_command(CLI::App& app);
// import and rectify (cli/import_command.cpp), added under `btf`.
void add_import_commands(CLI::App& btf);
// compress, decode, eval, sweep (cli/compress_command.cpp).
void add_compress_commands(CLI::App& btf);
// `bench btf` and `bench btfc` (cli/btf_bench.cpp), added under `bench`.
void add_btf_bench_commands(CLI::App& bench);
}  // namespace roadlux::btf
