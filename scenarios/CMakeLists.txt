# roadlux::scenarios — the road model (scene files, centreline, tiled mesh), drives, replays and
# assessment sessions. Depends on protocol and support only; the renderer draws its road.
add_library(roadlux_scenarios src/road_scene.cpp src/route_drive.cpp src/recording.cpp)
add_library(roadlux::scenarios ALIAS roadlux_scenarios)
target_include_directories(roadlux_scenarios PUBLIC include)
target_link_libraries(roadlux_scenarios PUBLIC roadlux::protocol roadlux::support glm::glm
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json PkgConfig::GEOGRAPHICLIB)

roadlux_add_resources(DESTINATION scenes FILES scenes/country-road.json)

# `roadlux scenario`, `record`, `replay`.
add_library(roadlux_scenarios_cli cli/scenario_command.cpp cli/record_replay_command.cpp)
add_library(roadlux::scenarios_cli ALIAS roadlux_scenarios_cli)
target_include_directories(roadlux_scenarios_cli PUBLIC cli/include)
target_link_libraries(roadlux_scenarios_cli PUBLIC roadlux::scenarios CLI11::CLI11
  PRIVATE roadlux::protocol_cli roadlux::support roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json)
