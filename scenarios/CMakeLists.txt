# roadlux::scenarios — drives, replays and assessment sessions (depends on protocol only).
add_library(roadlux_scenarios src/route_drive.cpp)
add_library(roadlux::scenarios ALIAS roadlux_scenarios)
target_include_directories(roadlux_scenarios PUBLIC include)
target_link_libraries(roadlux_scenarios PUBLIC roadlux::protocol PRIVATE roadlux::warnings roadlux::sanitizers)
