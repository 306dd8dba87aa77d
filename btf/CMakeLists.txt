# roadlux::btf — BTF model, samplings, .btf files, virtual acquisition, import, compression.
add_library(roadlux_btf
  src/sampling.cpp
  src/half.cpp
  src/btf_file.cpp
  src/mesostructure.cpp
  src/synth.cpp
  src/import.cpp
  src/kmeans.cpp
  src/compress.cpp
  src/btfc.cpp
  src/water_layer.cpp)
add_library(roadlux::btf ALIAS roadlux_btf)
target_include_directories(roadlux_btf PUBLIC include)
target_link_libraries(roadlux_btf PUBLIC roadlux::support glm::glm nlohmann_json::nlohmann_json
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt embree TBB::tbb PkgConfig::ZSTD PkgConfig::OIIO Eigen3::Eigen)

roadlux_add_resources(DESTINATION plots FILES tools/plot_compression.py)

# `roadlux btf ...` and `roadlux bench btf|btfc`
add_library(roadlux_btf_cli cli/btf_command.cpp cli/import_command.cpp cli/compress_command.cpp cli/btf_bench.cpp)
add_library(roadlux::btf_cli ALIAS roadlux_btf_cli)
target_include_directories(roadlux_btf_cli PUBLIC cli/include)
target_link_libraries(roadlux_btf_cli PUBLIC roadlux::btf CLI11::CLI11
  PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json PkgConfig::OIIO Eigen3::Eigen)
