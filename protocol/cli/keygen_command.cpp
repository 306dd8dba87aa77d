// roadlux keygen: a CURVE key pair for the server or a client, and the options every client
// command shares to use one.

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "roadlux/protocol/cli.hpp"
#include "roadlux/protocol/curve.hpp"

namespace roadlux::protocol {

void add_curve_client_options(CLI::App& cmd, CurveClientConfig& cfg) {
  auto* key = cmd.add_option("--curve-key", cfg.key_file, "This client's CURVE key pair (CLIENT.key from roadlux keygen)")
                  ->check(CLI::ExistingFile);
  auto* server = cmd.add_option("--curve-server", cfg.server_key_file, "The server's public key (SERVER.pub)")
                     ->check(CLI::ExistingFile);
  key->needs(server);
  server->needs(key);
}

std::optional<CurveClientKeys> curve_client_keys_or_throw(const CurveClientConfig& cfg, const char* command) {
  auto keys = load_curve_client(cfg);
  if (!keys) throw CLI::RuntimeError(fmt::format("roadlux {}: {}", command, keys.message()), 2);
  return *keys;
}

void add_keygen_command(CLI::App& app) {
  auto name = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("keygen", "Make a CURVE key pair: NAME.key (secret, mode 0600) and NAME.pub");
  cmd->footer(
      "CURVE encrypts and authenticates both sockets. Make one pair for the server and one per client;\n"
      "copy each client's .pub into the folder given to serve --curve-clients, and the server's .pub to the clients.\n"
      "  roadlux keygen -o server && roadlux keygen -o clients/sim\n"
      "  roadlux serve --curve-key server.key --curve-clients clients ...\n"
      "  roadlux ctl --curve-key clients/sim.key --curve-server server.pub ping");
  cmd->add_option("-o,--output", *name, "Name of the pair: writes NAME.key and NAME.pub (never overwrites)")->required();
  cmd->callback([name] {
    auto keys = generate_curve_key_pair();
    if (!keys) throw CLI::RuntimeError("roadlux keygen: " + keys.message(), 2);
    if (auto w = write_curve_key_files(*name, *keys); !w) throw CLI::RuntimeError("roadlux keygen: " + w.message(), 2);
    fmt::print("{}.key (secret) and {}.pub: public key {}\n", *name, *name, keys->public_key);
  });
}

}  // namespace roadlux::protocol
