# The attack suite (issue 14, label attack; docs/security.md, "Attacks from inside the domain"):
# cdcr-rogue is what anyone on the domain can build without the project: its own fastddsgen run of
# idl/cdcr_msgs.idl into this build folder, QoS written by hand, linked with Fast DDS alone (no target
# of the project). The tests start the real services and turn it loose on them. Domains 51-52.
if(NOT COMMAND cdcr_harness_test)
  return()
endif()
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(rogue_gen ${CMAKE_CURRENT_BINARY_DIR}/rogue_gen)
set(rogue_gen_sources ${rogue_gen}/cdcr_msgs.h ${rogue_gen}/cdcr_msgs.cxx ${rogue_gen}/cdcr_msgsPubSubTypes.h
                      ${rogue_gen}/cdcr_msgsPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${rogue_gen_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${rogue_gen}
  COMMAND ${FASTDDSGEN} -replace -d ${rogue_gen} ${PROJECT_SOURCE_DIR}/idl/cdcr_msgs.idl
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/cdcr_msgs.idl
  COMMENT "fastddsgen cdcr_msgs.idl for cdcr-rogue"
  VERBATIM)
add_executable(cdcr-rogue rogue.cpp ${rogue_gen_sources})
target_include_directories(cdcr-rogue SYSTEM PRIVATE ${rogue_gen})
target_link_libraries(cdcr-rogue PRIVATE fastrtps fastcdr)
set_source_files_properties(${rogue_gen_sources} TARGET_DIRECTORY cdcr-rogue PROPERTIES COMPILE_OPTIONS -w)
set_target_properties(cdcr-rogue PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

cdcr_harness_test(cdcr_attack_tests attack attack_test.cpp)
target_compile_definitions(cdcr_attack_tests PRIVATE CDCR_ROGUE_EXE="$<TARGET_FILE:cdcr-rogue>")
add_dependencies(cdcr_attack_tests cdcr-rogue)
target_link_libraries(cdcr_attack_tests PRIVATE cdcr::recorder)   # reads back its recording
