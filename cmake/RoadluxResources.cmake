# Shipped resources (lamps, scenes, test tables, plot scripts) live in share/roadlux, beside the
# executable's folder: build/share/roadlux in the build tree (copied at build time) and
# PREFIX/share/roadlux after `cmake --install`. roadlux::support::find_resource looks there.
#   roadlux_add_resources(DESTINATION <subdir of share/roadlux> FILES a b ...)
add_custom_target(roadlux_resources ALL)
function(roadlux_add_resources)
  cmake_parse_arguments(ARG "" "DESTINATION" "FILES" ${ARGN})
  set(outputs)
  foreach(f ${ARG_FILES})
    get_filename_component(abs ${f} ABSOLUTE)
    get_filename_component(name ${f} NAME)
    set(out ${CMAKE_BINARY_DIR}/share/roadlux/${ARG_DESTINATION}/${name})
    add_custom_command(OUTPUT ${out}
      COMMAND ${CMAKE_COMMAND} -E copy_if_different ${abs} ${out}
      DEPENDS ${abs} VERBATIM)
    list(APPEND outputs ${out})
  endforeach()
  # One target per calling folder and destination (two modules may both ship plots).
  file(RELATIVE_PATH here ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  string(MAKE_C_IDENTIFIER "${here}_${ARG_DESTINATION}" id)
  add_custom_target(roadlux_resources_${id} DEPENDS ${outputs})
  add_dependencies(roadlux_resources roadlux_resources_${id})
  install(FILES ${ARG_FILES} DESTINATION share/roadlux/${ARG_DESTINATION})
endfunction()
