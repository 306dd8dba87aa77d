#pragma once
// The protocol module's subcommands: `roadlux send`, `roadlux ctl` and `roadlux keygen`.

#include "roadlux/protocol/curve.hpp"

namespace CLI {
class App;
}

namespace roadlux::protocol {

void add_send_command(CLI::App& app);
void add_ctl_command(CLI::App& app);
void add_keygen_command(CLI::App& app);

// --curve-key CLIENT.key and --curve-server SERVER.pub, for every client command.
void add_curve_client_options(CLI::App& cmd, CurveClientConfig& cfg);
// The keys those options name, or a CLI error that says what is wrong with them.
std::optional<CurveClientKeys> curve_client_keys_or_throw(const CurveClientConfig& cfg, const char* command);

}  // namespace roadlux::protocol
