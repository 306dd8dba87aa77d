# roadlux::support — the bottom library: errors, atomic writes, resource lookup, plot scripts,
# progress. No GL, no ZeroMQ; every other module depends on it.
add_library(roadlux_support src/error.cpp src/atomic_file.cpp src/read_file.cpp src/resources.cpp src/plot.cpp src/progress.cpp)
add_library(roadlux::support ALIAS roadlux_support)
target_include_directories(roadlux_support PUBLIC include)
target_link_libraries(roadlux_support PRIVATE roadlux::warnings roadlux::sanitizers fmt::fmt)
