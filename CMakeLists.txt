cmake_minimum_required(VERSION 3.22)
project(roadlux VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(ROADLUX_BUILD_TESTS "Build the test suite" ON)
option(ROADLUX_WERROR "Treat warnings as errors" OFF)
option(ROADLUX_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RoadluxWarnings)
include(RoadluxDependencies)
include(RoadluxShaders)
include(RoadluxResources)

add_subdirectory(support)
add_subdirectory(protocol)
add_subdirectory(btf)
add_subdirectory(headlamps)
add_subdirectory(scenarios)
add_subdirectory(visual_server)

if(ROADLUX_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

