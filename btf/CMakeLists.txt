# roadlux::btf — BTF model, samplings, formats, acquisition, compression.
add_library(roadlux_btf src/sampling.cpp)
add_library(roadlux::btf ALIAS roadlux_btf)
target_include_directories(roadlux_btf PUBLIC include)
target_link_libraries(roadlux_btf PUBLIC glm::glm PRIVATE roadlux::warnings roadlux::sanitizers)
