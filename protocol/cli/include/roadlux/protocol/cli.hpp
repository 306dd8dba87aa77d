#pragma once
// The protocol module's subcommands: `roadlux send` and `roadlux ctl`.

namespace CLI {
class App;
}

namespace roadlux::protocol {

void add_send_command(CLI::App& app);
void add_ctl_command(CLI::App& app);

}  // namespace roadlux::protocol
