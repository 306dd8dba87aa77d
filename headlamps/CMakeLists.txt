# roadlux::headlamps — photometry readers, photometric model, lamps on a vehicle, assessment.
add_library(roadlux_headlamps
  src/point_source.cpp
  src/photometry.cpp
  src/photometry_io.cpp
  src/generate.cpp
  src/lamp_set.cpp
  src/assessment.cpp)
add_library(roadlux::headlamps ALIAS roadlux_headlamps)
target_include_directories(roadlux_headlamps PUBLIC include)
# The test-point table and the plot script are read from the source tree (or from the
# directories that ROADLUX_HEADLAMPS_DATA_DIR / _TOOLS_DIR name at run time).
target_compile_definitions(roadlux_headlamps PRIVATE
  ROADLUX_HEADLAMPS_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  ROADLUX_HEADLAMPS_TOOLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tools")
target_link_libraries(roadlux_headlamps PUBLIC glm::glm nlohmann_json::nlohmann_json
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt)

# `roadlux lamp ...`
add_library(roadlux_headlamps_cli cli/lamp_command.cpp)
add_library(roadlux::headlamps_cli ALIAS roadlux_headlamps_cli)
target_include_directories(roadlux_headlamps_cli PUBLIC cli/include)
target_link_libraries(roadlux_headlamps_cli PUBLIC roadlux::headlamps CLI11::CLI11
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json)
