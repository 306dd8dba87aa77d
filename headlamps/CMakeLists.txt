# roadlux::headlamps — photometry readers, photometric model, lamps on a vehicle, assessment.
add_library(roadlux_headlamps
  src/point_source.cpp
  src/photometry.cpp
  src/photometry_io.cpp
  src/generate.cpp
  src/lamp_set.cpp
  src/lamp_table.cpp
  src/assessment.cpp)
add_library(roadlux::headlamps ALIAS roadlux_headlamps)
target_include_directories(roadlux_headlamps PUBLIC include)
target_link_libraries(roadlux_headlamps PUBLIC roadlux::support glm::glm nlohmann_json::nlohmann_json
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt)

# Shipped data, found at run time in share/roadlux (support::find_resource).
roadlux_add_resources(DESTINATION headlamps FILES data/unece_r112_class_b_passing_beam.json)
roadlux_add_resources(DESTINATION lamps FILES lamps/low-beam.ies lamps/low-beam-wide.ies lamps/high-beam.ies
  lamps/lampset-a.json lamps/lampset-b.json)
roadlux_add_resources(DESTINATION plots FILES tools/plot_photometry.py)

# `roadlux lamp ...` and `roadlux bench lamp`
add_library(roadlux_headlamps_cli cli/lamp_command.cpp cli/lamp_bench.cpp)
add_library(roadlux::headlamps_cli ALIAS roadlux_headlamps_cli)
target_include_directories(roadlux_headlamps_cli PUBLIC cli/include)
target_link_libraries(roadlux_headlamps_cli PUBLIC roadlux::headlamps CLI11::CLI11
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json)
