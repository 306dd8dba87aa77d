# Three kinds of test (DESIGN.md): unit (CPU only), gl (need a context: llvmpipe under EGL
# here, a GPU elsewhere) and integration (real processes on loopback). All run under ctest.
include(GoogleTest)

add_library(roadlux_test_support STATIC support/process.cpp)
target_include_directories(roadlux_test_support PUBLIC support)
target_link_libraries(roadlux_test_support PUBLIC GTest::gtest PRIVATE roadlux::warnings)

add_executable(roadlux_unit_tests
  unit/codec_test.cpp
  unit/validate_test.cpp
  unit/pose_test.cpp
  unit/road_scene_test.cpp
  unit/frame_inputs_test.cpp
  unit/support_test.cpp
  unit/sun_test.cpp
  unit/sampling_test.cpp
  unit/point_source_test.cpp
  unit/route_drive_test.cpp
  unit/photometry_test.cpp
  unit/photometry_io_test.cpp
  unit/lamp_table_test.cpp
  unit/airlight_test.cpp
  unit/lamp_tiles_test.cpp
  unit/lamp_assessment_test.cpp
  unit/btf_file_test.cpp
  unit/btf_synth_test.cpp
  unit/water_layer_test.cpp
  unit/btf_import_test.cpp
  unit/btf_compress_test.cpp
  unit/recording_test.cpp
  unit/import_test.cpp
  unit/session_test.cpp
  unit/drive_spec_test.cpp
  unit/btf_surface_test.cpp)
target_compile_definitions(roadlux_unit_tests PRIVATE ROADLUX_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenarios/scenes"
  ROADLUX_LAMPS_DIR="${PROJECT_SOURCE_DIR}/headlamps/lamps"
  ROADLUX_HEADLAMPS_DATA="${PROJECT_SOURCE_DIR}/headlamps/data" ROADLUX_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
add_dependencies(roadlux_unit_tests roadlux_resources)
target_link_libraries(roadlux_unit_tests PRIVATE roadlux::support roadlux::protocol roadlux::visual_server roadlux::btf
  roadlux::headlamps roadlux::scenarios roadlux::sessions roadlux_osi3 fmt::fmt PkgConfig::OIIO Eigen3::Eigen TBB::tbb GTest::gtest_main roadlux::warnings roadlux::sanitizers)
gtest_discover_tests(roadlux_unit_tests TEST_PREFIX "unit." PROPERTIES LABELS unit TIMEOUT 60)

add_executable(roadlux_gl_tests gl/renderer_gltest.cpp gl/headlamps_gltest.cpp gl/btf_gltest.cpp)
target_compile_definitions(roadlux_gl_tests PRIVATE ROADLUX_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
  ROADLUX_LAMPS_DIR="${PROJECT_SOURCE_DIR}/headlamps/lamps")
target_link_libraries(roadlux_gl_tests PRIVATE roadlux::visual_server roadlux::scenarios roadlux::btf roadlux::support PkgConfig::OIIO GTest::gtest_main nlohmann_json::nlohmann_json
  roadlux::warnings roadlux::sanitizers)
gtest_discover_tests(roadlux_gl_tests TEST_PREFIX "gl." PROPERTIES LABELS gl TIMEOUT 120)

add_executable(roadlux_integration_tests integration/server_integration_test.cpp integration/lamp_cli_integration_test.cpp
  integration/btf_cli_integration_test.cpp)
target_compile_definitions(roadlux_integration_tests PRIVATE ROADLUX_EXE="$<TARGET_FILE:roadlux>"
  ROADLUX_LAMPS_DIR="${PROJECT_SOURCE_DIR}/headlamps/lamps" ROADLUX_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  ROADLUX_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenarios/scenes")
target_link_libraries(roadlux_integration_tests PRIVATE roadlux_test_support roadlux::protocol
  roadlux::visual_server roadlux::headlamps roadlux::btf PkgConfig::OIIO nlohmann_json::nlohmann_json fmt::fmt GTest::gtest_main
  roadlux::warnings
  roadlux::sanitizers)
add_dependencies(roadlux_integration_tests roadlux)
gtest_discover_tests(roadlux_integration_tests TEST_PREFIX "integration." PROPERTIES LABELS integration TIMEOUT 180)

# Mutation fuzzing of the photometry readers (deterministic; libFuzzer needs clang, which the
# project does not require).
add_executable(roadlux_fuzz_tests fuzz/photometry_fuzz_test.cpp)
target_link_libraries(roadlux_fuzz_tests PRIVATE roadlux::headlamps fmt::fmt GTest::gtest_main roadlux::warnings
  roadlux::sanitizers)
gtest_discover_tests(roadlux_fuzz_tests TEST_PREFIX "fuzz." PROPERTIES LABELS fuzz TIMEOUT 300)

# `cmake --install` into a moved prefix: the installed executable finds its resources.
add_test(NAME integration.InstallWorksWithTheTreesOutOfReach
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/install_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(integration.InstallWorksWithTheTreesOutOfReach PROPERTIES LABELS integration TIMEOUT 180)

# The seeds of tests/fuzz/corpus/ that the CLI cannot make (tests/fuzz/make_corpus.sh).
add_executable(roadlux_fuzz_seeds EXCLUDE_FROM_ALL fuzz/make_seeds.cpp)
target_link_libraries(roadlux_fuzz_seeds PRIVATE roadlux::protocol roadlux::protocol_cli roadlux::headlamps roadlux::scenarios fmt::fmt roadlux::warnings)

# libFuzzer targets (preset `fuzz`, clang): fuzz_<name> reads tests/fuzz/corpus/<name>/ as its
# seeds. scripts/fuzz.sh runs them (CI: a short fixed time each; --runs N for the long count).
if(ROADLUX_FUZZ)
  set(ROADLUX_FUZZ_TARGETS envelope ies ldt btf btfc scene lamp_set rlxr osi esmini)
  foreach(name ${ROADLUX_FUZZ_TARGETS})
    add_executable(fuzz_${name} fuzz/targets/${name}_fuzz.cpp)
    target_link_libraries(fuzz_${name} PRIVATE roadlux::protocol roadlux::headlamps roadlux::btf roadlux::scenarios
      roadlux::visual_server roadlux::support roadlux::sanitizers)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_compile_definitions(fuzz_${name} PRIVATE ROADLUX_LAMPS_DIR="${PROJECT_SOURCE_DIR}/headlamps/lamps"
      ROADLUX_FUZZ_CORPUS="${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus")
  endforeach()
  add_custom_target(roadlux_fuzz_targets)
  add_dependencies(roadlux_fuzz_targets roadlux_resources)  # the shipped lamp sets the envelope target loads
  foreach(name ${ROADLUX_FUZZ_TARGETS})
    add_dependencies(roadlux_fuzz_targets fuzz_${name})
  endforeach()
endif()
