# Wire types of the services. fastddsgen runs at build time into the build tree (never the source tree);
# consumers include "idl/cdcr_msgs.h" / "idl/cdcr_msgsPubSubTypes.h" and link cdcr::idl.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)   # Debian 12: libfastrtps-dev ships fastrtps-config.cmake (target fastrtps)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(cdcr_idl_files cdcr_msgs.idl)
set(cdcr_idl_gen_root ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(cdcr_idl_gen_dir ${cdcr_idl_gen_root}/idl)

set(cdcr_idl_sources)
foreach(idl ${cdcr_idl_files})
  get_filename_component(stem ${idl} NAME_WE)
  set(outputs ${cdcr_idl_gen_dir}/${stem}.h ${cdcr_idl_gen_dir}/${stem}.cxx
              ${cdcr_idl_gen_dir}/${stem}PubSubTypes.h ${cdcr_idl_gen_dir}/${stem}PubSubTypes.cxx)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${cdcr_idl_gen_dir}
    COMMAND ${FASTDDSGEN} -replace -d ${cdcr_idl_gen_dir} ${CMAKE_CURRENT_SOURCE_DIR}/${idl}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${idl}
    COMMENT "fastddsgen ${idl}"
    VERBATIM)
  list(APPEND cdcr_idl_sources ${outputs})
endforeach()

add_library(cdcr_idl ${cdcr_idl_sources})
add_library(cdcr::idl ALIAS cdcr_idl)
# SYSTEM: the generated headers must not bring warnings into the code that includes them.
target_include_directories(cdcr_idl SYSTEM PUBLIC ${cdcr_idl_gen_root})
target_link_libraries(cdcr_idl PUBLIC fastrtps fastcdr)
# Generated code is not ours to fix: no warnings from it (the project adds -Wall -Wextra -Wpedantic).
set_source_files_properties(${cdcr_idl_sources} TARGET_DIRECTORY cdcr_idl PROPERTIES COMPILE_OPTIONS -w)
set_target_properties(cdcr_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
