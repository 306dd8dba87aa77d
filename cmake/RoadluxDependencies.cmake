# Every dependency is a Debian package; nothing is downloaded at configure time.
# A missing package stops configure with the command that installs it.
include(FindPackageHandleStandardArgs)
find_package(PkgConfig REQUIRED)

macro(roadlux_require found debian_package what)
  if(NOT ${found})
    message(FATAL_ERROR "roadlux needs ${what}. Install it with:\n"
      "  sudo apt-get install ${debian_package}\n"
      "or run scripts/setup.sh, which installs everything roadlux needs.")
  endif()
endmacro()

find_package(Threads REQUIRED)

find_package(Protobuf 3.12 QUIET)
roadlux_require(Protobuf_FOUND "libprotobuf-dev protobuf-compiler" "protobuf >= 3.12")
if(NOT Protobuf_PROTOC_EXECUTABLE)
  roadlux_require(FALSE "protobuf-compiler" "protoc")
endif()

pkg_check_modules(ZMQ QUIET IMPORTED_TARGET libzmq>=4.3)
roadlux_require(ZMQ_FOUND "libzmq3-dev" "ZeroMQ >= 4.3")
find_package(cppzmq 4.8 QUIET)
roadlux_require(cppzmq_FOUND "cppzmq-dev" "cppzmq >= 4.8")

find_package(glm QUIET)
roadlux_require(glm_FOUND "libglm-dev" "GLM")

pkg_check_modules(EPOXY QUIET IMPORTED_TARGET epoxy>=1.5)
roadlux_require(EPOXY_FOUND "libepoxy-dev" "libepoxy >= 1.5")
pkg_check_modules(EGL QUIET IMPORTED_TARGET egl)
roadlux_require(EGL_FOUND "libegl-dev libegl-mesa0 libgl1-mesa-dri" "EGL")
find_package(glfw3 3.3 QUIET)
roadlux_require(glfw3_FOUND "libglfw3-dev" "GLFW >= 3.3")

# pkg-config rather than OpenImageIO's CMake package: Debian 12's exported target names
# /usr/include/opencv4, which exists only with OpenCV installed.
pkg_check_modules(OIIO QUIET IMPORTED_TARGET OpenImageIO>=2.2)
roadlux_require(OIIO_FOUND "libopenimageio-dev" "OpenImageIO >= 2.2")

pkg_check_modules(GEOGRAPHICLIB QUIET IMPORTED_TARGET geographiclib>=1.50)
roadlux_require(GEOGRAPHICLIB_FOUND "libgeographiclib-dev" "GeographicLib >= 1.50")

find_package(embree 3.12 QUIET)
roadlux_require(embree_FOUND "libembree-dev" "Embree 3")
find_package(TBB QUIET)
roadlux_require(TBB_FOUND "libtbb-dev" "oneTBB")
pkg_check_modules(ZSTD QUIET IMPORTED_TARGET libzstd>=1.4)
roadlux_require(ZSTD_FOUND "libzstd-dev" "zstd >= 1.4")

find_package(Eigen3 3.3 QUIET NO_MODULE)
roadlux_require(Eigen3_FOUND "libeigen3-dev" "Eigen 3")

find_package(CLI11 2.1 QUIET)
roadlux_require(CLI11_FOUND "libcli11-dev" "CLI11 >= 2.1")
find_package(nlohmann_json 3.9 QUIET)
roadlux_require(nlohmann_json_FOUND "nlohmann-json3-dev" "nlohmann-json >= 3.9")
find_package(fmt 9 QUIET)
roadlux_require(fmt_FOUND "libfmt-dev" "fmt >= 9")

if(ROADLUX_BUILD_TESTS)
  find_package(GTest 1.10 QUIET)
  roadlux_require(GTest_FOUND "libgtest-dev libgmock-dev" "GoogleTest >= 1.10")
endif()
