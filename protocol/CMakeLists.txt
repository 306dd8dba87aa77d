# roadlux::protocol — roadlux.v1 messages, codec, validation, ZeroMQ transport.
set(ROADLUX_PROTOS
  roadlux/v1/types.proto
  roadlux/v1/state.proto
  roadlux/v1/control.proto
  roadlux/v1/envelope.proto)

add_library(roadlux_protocol
  src/codec.cpp
  src/validate.cpp
  src/pose.cpp
  src/transport.cpp
  src/state_json.cpp
  src/curve.cpp
  ${ROADLUX_PROTOS})
add_library(roadlux::protocol ALIAS roadlux_protocol)
set(ROADLUX_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${ROADLUX_PROTO_OUT})
protobuf_generate(TARGET roadlux_protocol LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${ROADLUX_PROTO_OUT})
target_include_directories(roadlux_protocol PUBLIC include ${ROADLUX_PROTO_OUT})
target_link_libraries(roadlux_protocol
  PUBLIC roadlux::support protobuf::libprotobuf cppzmq PkgConfig::ZMQ glm::glm nlohmann_json::nlohmann_json
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt)
# Generated protobuf code does not meet our warning flags; only our sources get them.
set_source_files_properties(${ROADLUX_PROTO_OUT}/roadlux/v1/types.pb.cc
  ${ROADLUX_PROTO_OUT}/roadlux/v1/state.pb.cc ${ROADLUX_PROTO_OUT}/roadlux/v1/control.pb.cc
  ${ROADLUX_PROTO_OUT}/roadlux/v1/envelope.pb.cc PROPERTIES COMPILE_OPTIONS "-w")

# Subcommands `send` and `ctl`; the library itself never depends on the CLI.
add_library(roadlux_protocol_cli cli/send_command.cpp cli/ctl_command.cpp cli/keygen_command.cpp cli/protocol_bench.cpp)
add_library(roadlux::protocol_cli ALIAS roadlux_protocol_cli)
target_include_directories(roadlux_protocol_cli PUBLIC cli/include)
target_link_libraries(roadlux_protocol_cli PUBLIC roadlux::protocol CLI11::CLI11
  PRIVATE roadlux::support roadlux::warnings roadlux::sanitizers fmt::fmt)
