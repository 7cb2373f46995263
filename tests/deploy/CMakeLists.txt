# Container deployment checks (issue 4, "Containers"; ctest label deploy): docker-compose.yml is
# validated with `docker-compose config` and compared with the launch files and the build, the
# Dockerfile is checked statically. No Docker engine is needed (none runs on CI machines).

# The executables this build makes (not the test executables, which cdcr_add_tests puts in tests/),
# as "name<TAB>path" lines. Collected at the end of the top-level directory, so that targets defined
# after this folder count too.
function(cdcr_deploy_collect_executables dir out_targets)
  set(found)
  get_property(targets DIRECTORY "${dir}" PROPERTY BUILDSYSTEM_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    get_target_property(output_dir ${target} RUNTIME_OUTPUT_DIRECTORY)
    if(type STREQUAL "EXECUTABLE" AND NOT output_dir STREQUAL "${CMAKE_BINARY_DIR}/tests")
      list(APPEND found ${target})
    endif()
  endforeach()
  get_property(subdirs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
  foreach(sub IN LISTS subdirs)
    cdcr_deploy_collect_executables("${sub}" sub_found)
    list(APPEND found ${sub_found})
  endforeach()
  set(${out_targets} ${found} PARENT_SCOPE)
endfunction()

function(cdcr_deploy_write_executables output test_target)
  cdcr_deploy_collect_executables("${CMAKE_SOURCE_DIR}" executables)
  set(content "")
  foreach(target IN LISTS executables)
    string(APPEND content "$<TARGET_FILE_NAME:${target}>\t$<TARGET_FILE:${target}>\n")
  endforeach()
  file(GENERATE OUTPUT "${output}" CONTENT "${content}")
  # Built before the test: the executables the image ships (the Dockerfile's ARG CDCR_EXECUTABLES),
  # whose shared-library needs it reads; not all of them (cdcr-bench is not needed here).
  set_property(DIRECTORY "${CMAKE_SOURCE_DIR}" APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/Dockerfile")
  file(STRINGS "${PROJECT_SOURCE_DIR}/Dockerfile" shipped_line REGEX "^ARG CDCR_EXECUTABLES=")
  string(REGEX REPLACE "^ARG CDCR_EXECUTABLES=\"?([^\"]*)\"?$" "\\1" shipped "${shipped_line}")
  separate_arguments(shipped)
  foreach(exe IN LISTS shipped)
    if(exe IN_LIST executables)
      add_dependencies(${test_target} ${exe})
    endif()
  endforeach()
endfunction()

set(cdcr_deploy_executables_file "${CMAKE_CURRENT_BINARY_DIR}/cmake_executables.tsv")
cdcr_add_tests(cdcr_deploy_tests LIBS cdcr::launch yaml-cpp LABELS deploy SOURCES deploy_test.cpp)
target_compile_definitions(cdcr_deploy_tests PRIVATE
  CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CDCR_BINARY_DIR="${CMAKE_BINARY_DIR}"
  CDCR_EXECUTABLES_FILE="${cdcr_deploy_executables_file}"
  CDCR_DEPLOY_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}/cache")  # docker-compose config outputs
# The arguments are bound now (EVAL), the call runs when the top-level directory is done.
cmake_language(EVAL CODE
  "cmake_language(DEFER DIRECTORY \"${CMAKE_SOURCE_DIR}\" CALL cdcr_deploy_write_executables
     \"${cdcr_deploy_executables_file}\" cdcr_deploy_tests)")

# The compose file's services run without Docker (deploy/compose/rehearse.sh): the image's install
# step into a staging root, every service as its command, user and working directory, the demo run,
# the report. It needs root (unshare, setpriv) and reports SKIPPED without it.
add_test(NAME cdcr_compose_rehearsal
         COMMAND bash ${PROJECT_SOURCE_DIR}/deploy/compose/rehearse.sh --build-dir ${CMAKE_BINARY_DIR}
                 --out ${CMAKE_CURRENT_BINARY_DIR}/rehearsal
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cdcr_compose_rehearsal PROPERTIES LABELS deploy TIMEOUT 300 RUN_SERIAL TRUE
                     SKIP_REGULAR_EXPRESSION "rehearse.sh: needs root"
                     FAIL_REGULAR_EXPRESSION "exit code [1-9]|had already ended|cycles without a controller's command while tracking: [1-9]")
