// roadlux serve: run the visual server.

#include <atomic>
#include <csignal>
#include <cstdio>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli_util.hpp"
#include "roadlux/visual_server/cli.hpp"
#include "roadlux/visual_server/server.hpp"

namespace roadlux::visual_server {
namespace {
// SIGTERM/SIGINT end the loop through Server::stop() (an atomic store: signal-safe). A signal
// that comes before the server exists is remembered and honoured as soon as it does.
std::atomic<Server*> g_server{nullptr};
volatile std::sig_atomic_t g_stop_early = 0;
extern "C" void on_signal(int) {
  if (Server* s = g_server.load()) s->stop();
  else g_stop_early = 1;
}
}  // namespace

void add_serve_command(CLI::App& app) {
  auto cfg = std::make_shared<ServerConfig>();
  auto size = std::make_shared<std::string>("640x480");
  auto* cmd = app.add_subcommand("serve", "Run the visual server: render the road from streamed states");
  cmd->footer(
      "The state stream is a SUB socket (latest state wins); control is a ROUTER socket (REQ clients).\n"
      "Both bind on 127.0.0.1 by default; tcp://127.0.0.1:* picks a free port (printed, and written with\n"
      "--endpoints-file). Without CURVE only loopback and ipc endpoints are accepted. Example:\n"
      "  roadlux serve --headless --size 320x240 --state-bind tcp://127.0.0.1:5555 --control tcp://127.0.0.1:5556\n"
      "With CURVE (see roadlux keygen --help):\n"
      "  roadlux serve --state-bind tcp://*:5555 --control tcp://*:5556 --curve-key server.key --curve-clients clients/");
  auto headless_flag = std::make_shared<bool>(true);
  auto* headless = cmd->add_flag("--headless", *headless_flag, "Render off-screen through EGL (the default)");
  auto* window = cmd->add_flag("--window", cfg->window, "Render into a GLFW window");
  headless->excludes(window);
  cmd->add_option("--size", *size, "Framebuffer size WIDTHxHEIGHT, pixels")->capture_default_str();
  cmd->add_option("--state-bind", cfg->state_endpoint, "Endpoint to bind the state SUB socket")->capture_default_str();
  cmd->add_option("--control", cfg->control_endpoint, "Endpoint to bind the control ROUTER socket")->capture_default_str();
  cmd->add_option("--scene", cfg->scene_path, "Scene file (JSON); default: the built-in country road")
      ->check(CLI::ExistingFile);
  cmd->add_option("--assets", cfg->asset_root, "Asset root for load-scene requests (default: the folder of --scene; none without it)")
      ->check(CLI::ExistingDirectory);
  auto* ckey = cmd->add_option("--curve-key", cfg->curve_key_file, "CURVE: the server's key pair (SERVER.key from roadlux keygen)")
                   ->check(CLI::ExistingFile);
  auto* cdir = cmd->add_option("--curve-clients", cfg->curve_clients_dir, "CURVE: folder of the admitted clients' .pub files")
                   ->check(CLI::ExistingDirectory);
  ckey->needs(cdir);
  cdir->needs(ckey);
  cmd->add_flag("--allow-remote", cfg->allow_remote, "Without CURVE, bind non-loopback addresses anyway (anyone who reaches them is trusted)");
  cmd->add_option("--fps", cfg->fps, "Frames per second; 0 renders only when a new state (scene, lamps) arrives")
      ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--max-message-bytes", cfg->max_state_bytes, "Largest state message accepted, bytes (default 1 MiB)");
  cmd->add_option("--endpoints-file", cfg->endpoints_file, "Write the bound endpoints to this JSON file");
  cmd->add_option("--tap", cfg->tap_endpoint, "Bind a PUB socket that republishes every accepted state and rendering change (for roadlux record)");
  cmd->add_flag("--quiet", cfg->quiet, "No log lines on stderr");
  cmd->add_option("--exposure", cfg->adaptation_cd_m2,
                  "Fixed adaptation luminance of the tone map, cd/m2, shown as mid-grey (default: automatic, never below the "
                  "mesopic 0.57 cd/m2 at night); PNG only, EXR keeps cd/m2")
      ->check(CLI::Range(1e-4, 1e6));
  cmd->add_option("--lamp-cull", cfg->lamp_cull_cd_m2,
                  "Leave a lamp out of the 32-pixel tiles where a bound of its luminance on the road and ground is below this, "
                  "cd/m2 (each pixel then errs by at most this times the lamps left out); 0 evaluates every lamp on every pixel")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->callback([cfg, size, headless_flag] {  // the flag's storage must outlive parsing
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    parse_size(*size, &cfg->width, &cfg->height);
    Server server(*cfg);
    g_server = &server;
    if (g_stop_early) server.stop();
    const auto ran = server.run([&](const Endpoints& ep) {
      fmt::print("roadlux serve: state {} control {}{} ({}x{})\n", ep.state, ep.control, ep.tap.empty() ? "" : " tap " + ep.tap,
                 cfg->width, cfg->height);
      std::fflush(stdout);
    });
    g_server = nullptr;
    if (!ran) {
      fmt::print(stderr, "roadlux serve: {}\n", ran.message());
      throw CLI::RuntimeError(2);  // could not start: the message says why
    }
  });
}

}  // namespace roadlux::visual_server
