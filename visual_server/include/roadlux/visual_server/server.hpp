#pragma once
// The visual server: subscribes to the state stream (latest state wins), answers control
// requests, renders every frame and captures frames on request.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/visual_server/lamp_tiles.hpp"
#include "roadlux/support/error.hpp"
#include "roadlux/v1/envelope.pb.h"

namespace roadlux::visual_server {

struct ServerConfig {
  int width = 640, height = 480;
  bool window = false;
  std::string state_endpoint = "tcp://127.0.0.1:5555";    // bound (SUB)
  std::string control_endpoint = "tcp://127.0.0.1:5556";  // bound (ROUTER)
  std::string scene_path;        // empty: `scene`, else the built-in scene
  std::optional<scenarios::SceneDescription> scene;  // already loaded (the demo's), used when scene_path is empty
  // load-scene paths resolve inside it; empty: the folder of scene_path, and without a scene
  // file load-scene is refused (it used to default to the working directory).
  std::string asset_root;
  double fps = 60.0;             // frame pacing; 0 renders as soon as a new state arrives
  size_t max_state_bytes = 0;    // 0: protocol default
  size_t max_control_bytes = 0;  // 0: protocol default
  std::string endpoints_file;    // written (JSON) once the sockets are bound
  // A PUB socket that republishes every state the server accepted, as received, and every
  // control request that changed what it renders (set_state, load_scene, upload_photometry,
  // reset_sequence): what `roadlux record` records. Empty: none.
  std::string tap_endpoint;
  bool quiet = false;
  // A fixed adaptation luminance for the tone map, cd/m2 (shown as mid-grey); empty: the
  // automatic exposure with its mesopic floor (frame_inputs.hpp). EXR captures are unaffected.
  std::optional<double> adaptation_cd_m2;
  // The lamps' tile lists' threshold, cd/m2 (lamp_tiles.hpp; 0: every lamp on every pixel).
  double lamp_cull_cd_m2 = kDefaultLampCullCdM2;
  // CURVE: the server's key pair (a .key file) and a folder of the clients' .pub files; both
  // or neither. Without them the endpoints must be local (loopback, ipc) unless allow_remote.
  std::string curve_key_file;
  std::string curve_clients_dir;
  bool allow_remote = false;  // plain-text sockets on a non-loopback address: anyone there may shut it down
};

struct Endpoints {
  std::string state, control, tap;  // tap empty without --tap
};

class Server {
 public:
  explicit Server(ServerConfig config);
  ~Server();
  // Creates the GL context, the renderer and the sockets, then loops until shutdown or stop().
  // on_ready runs once the sockets are bound. Fails with the reason (scene, GL context,
  // sockets) when it cannot start; stops cleanly on shutdown, stop() or a signal.
  Result<void> run(const std::function<void(const Endpoints&)>& on_ready);
  void stop() { stop_requested_ = true; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_requested_{false};
};

}  // namespace roadlux::visual_server
