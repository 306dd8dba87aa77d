# Warnings and sanitizers as INTERFACE targets that every roadlux target links privately.
add_library(roadlux_warnings INTERFACE)
add_library(roadlux::warnings ALIAS roadlux_warnings)
target_compile_options(roadlux_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual -Wno-missing-field-initializers)
if(ROADLUX_WERROR)
  target_compile_options(roadlux_warnings INTERFACE -Werror)
endif()

add_library(roadlux_sanitizers INTERFACE)
add_library(roadlux::sanitizers ALIAS roadlux_sanitizers)
if(ROADLUX_SANITIZE)
  # GCC leaves float-cast-overflow out of "undefined" (clang, the fuzz preset, has it): a double
  # too large for an int is exactly what crafted files send.
  target_compile_options(roadlux_sanitizers INTERFACE -fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer)
  target_link_options(roadlux_sanitizers INTERFACE -fsanitize=address,undefined,float-cast-overflow)
endif()
if(ROADLUX_FUZZ)
  # Coverage instrumentation for libFuzzer in every roadlux target; undefined behaviour stops the
  # run like a crash does.
  target_compile_options(roadlux_sanitizers INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(roadlux_sanitizers INTERFACE -fsanitize=address,undefined)
endif()
