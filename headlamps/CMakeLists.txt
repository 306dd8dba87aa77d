# roadlux::headlamps — photometry readers, photometric model, lamps on a vehicle, assessment.
add_library(roadlux_headlamps src/point_source.cpp)
add_library(roadlux::headlamps ALIAS roadlux_headlamps)
target_include_directories(roadlux_headlamps PUBLIC include)
target_link_libraries(roadlux_headlamps PUBLIC glm::glm PRIVATE roadlux::warnings roadlux::sanitizers)
