# roadlux::scenarios — the road model (scene files, centreline, tiled mesh), drives, replays and
# assessment sessions. Depends on protocol and support only; the renderer draws its road.

# ASAM OSI 3.8.0, compiled from OSI's own descriptors (osi/README.md: where they come from and
# how scripts/osi_descriptors.py regenerates them). SensorView, GroundTruth and what they import.
set(ROADLUX_OSI_DESCRIPTORS ${CMAKE_CURRENT_SOURCE_DIR}/osi/osi3-3.8.0.desc)
set(ROADLUX_OSI_FILES osi_version osi_common osi_environment osi_trafficsign osi_trafficlight
  osi_roadmarking osi_lane osi_object osi_logicallane osi_referenceline osi_occupant osi_groundtruth
  osi_sensorviewconfiguration osi_route osi_hostvehicledata osi_sensorview)
set(ROADLUX_OSI_OUT ${CMAKE_CURRENT_BINARY_DIR}/osi-gen)
set(osi_protos)
set(osi_sources)
foreach(f ${ROADLUX_OSI_FILES})
  list(APPEND osi_protos osi3/${f}.proto)
  list(APPEND osi_sources ${ROADLUX_OSI_OUT}/osi3/${f}.pb.cc ${ROADLUX_OSI_OUT}/osi3/${f}.pb.h)
endforeach()
add_custom_command(OUTPUT ${osi_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ROADLUX_OSI_OUT}
  # descriptor.proto (OSI's version option) from the protobuf the build links.
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} --descriptor_set_in=${ROADLUX_OSI_DESCRIPTORS}
    -I${Protobuf_INCLUDE_DIRS} --cpp_out=${ROADLUX_OSI_OUT} ${osi_protos}
  DEPENDS ${ROADLUX_OSI_DESCRIPTORS}
  COMMENT "protoc: ASAM OSI 3.8.0 from its descriptors"
  VERBATIM)
add_library(roadlux_osi3 STATIC ${osi_sources})
target_include_directories(roadlux_osi3 SYSTEM PUBLIC ${ROADLUX_OSI_OUT})
target_link_libraries(roadlux_osi3 PUBLIC protobuf::libprotobuf PRIVATE roadlux::sanitizers)
target_compile_options(roadlux_osi3 PRIVATE -w)  # generated code, not ours to warn about

add_library(roadlux_scenarios src/road_scene.cpp src/route_drive.cpp src/recording.cpp src/osi_import.cpp
  src/esmini_import.cpp src/drive_spec.cpp)
add_library(roadlux::scenarios ALIAS roadlux_scenarios)
target_include_directories(roadlux_scenarios PUBLIC include)
target_link_libraries(roadlux_scenarios PUBLIC roadlux::protocol roadlux::support glm::glm
  PRIVATE roadlux_osi3 roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json PkgConfig::GEOGRAPHICLIB)

roadlux_add_resources(DESTINATION scenes FILES scenes/country-road.json scenes/night-country-road.json scenes/btf-country-road.json)

# `roadlux scenario`, `record`, `replay`.
add_library(roadlux_scenarios_cli cli/scenario_command.cpp cli/record_replay_command.cpp cli/import_command.cpp)
add_library(roadlux::scenarios_cli ALIAS roadlux_scenarios_cli)
target_include_directories(roadlux_scenarios_cli PUBLIC cli/include)
target_link_libraries(roadlux_scenarios_cli PUBLIC roadlux::scenarios CLI11::CLI11
  PRIVATE roadlux::protocol_cli roadlux::support roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json)

# Headlight-assessment sessions (`roadlux session run`): they render, so they depend on the
# visual server and the headlamps; the scenarios library itself does not.
add_library(roadlux_sessions src/session.cpp cli/session_command.cpp)
add_library(roadlux::sessions ALIAS roadlux_sessions)
target_include_directories(roadlux_sessions PUBLIC include cli/include)
target_link_libraries(roadlux_sessions PUBLIC roadlux::scenarios roadlux::headlamps CLI11::CLI11
  PRIVATE roadlux::visual_server roadlux::protocol roadlux::support roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json)
