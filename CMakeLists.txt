cmake_minimum_required(VERSION 3.25)
project(cdcr VERSION 0.1.0 LANGUAGES CXX)

# Control stack for a cable-driven continuum robot (see README.md). One library per component folder.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(GTest REQUIRED)
include(GoogleTest)
enable_testing()

# Every target may assert "no heap allocation here" with Eigen::internal::set_is_malloc_allowed(false).
# Eigen checks it with eigen_assert, which NDEBUG compiles out: it only fires in builds with asserts, at
# the allocating line. The tests' proof in every build type is tests/support/malloc_counter.hpp.
add_compile_definitions(EIGEN_RUNTIME_NO_MALLOC)
add_compile_options(-Wall -Wextra -Wpedantic)

# cdcr_add_tests(NAME [SERIAL] LIBS... SOURCES... [LABELS label]): one GoogleTest executable, discovered by ctest.
function(cdcr_add_tests name)
  cmake_parse_arguments(T "SERIAL" "" "LIBS;SOURCES;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # gtest_discover_tests drops all but the first of a list of labels: one label per test executable,
  # `unit` unless the caller names another (study, dds, ...).
  set(label unit)
  if(T_LABELS)
    list(GET T_LABELS 0 label)
  endif()
  set(serial FALSE)
  if(T_SERIAL)
    set(serial TRUE)  # never beside another test (e.g. processes killed while holding shared memory)
  endif()
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                       PROPERTIES LABELS ${label} RUN_SERIAL ${serial} DISCOVERY_TIMEOUT 30)
endfunction()

add_subdirectory(idl)
add_subdirectory(tools/ros2)   # the ROS 2 .msg package of the IDL (the MCAP tests decode with it)
add_subdirectory(config)
add_subdirectory(services)
add_subdirectory(model)
add_subdirectory(plant)
add_subdirectory(controller)
add_subdirectory(estimator)
add_subdirectory(supervisor)
add_subdirectory(recorder)
# The motor bridge's decisions, DDS-free, before the study: it runs the bridge's failsafe offline
# (RunSpec::commands_stop_s); the service (motor_bridge) is built on them.
add_library(cdcr_bridge_logic motor_bridge/bridge_logic.cpp)
add_library(cdcr::bridge_logic ALIAS cdcr_bridge_logic)
target_include_directories(cdcr_bridge_logic PUBLIC ${PROJECT_SOURCE_DIR})
add_subdirectory(tools/sim)
# Drivers for the real rig (before the motor bridge, which links the motor driver).
add_subdirectory(hardware)

# The service executables (docs/services.md): one folder each, a library plus a thin main.cpp.
option(CDCR_SERVICES "build the service executables" ON)
if(CDCR_SERVICES)
foreach(service_dir plant/service motor_bridge estimator/service controller/service
                    supervisor/service tools/launch tests/support tests/multiprocess tests/multihost
                    tests/security tests/attack tests/deploy tests/hardware tests/cli
                    tests/config tools/config)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${service_dir}/CMakeLists.txt)
    add_subdirectory(${service_dir})
  endif()
endforeach()
# After the services: the loop benchmark starts their executables (and cdcr::launch).
add_subdirectory(bench)
endif()

# Install: the executables to bin/, deploy/ (QoS, configuration presets, launch files, trajectories,
# host profiles, security scripts) to share/cdcr/, where the services look for the QoS file when the
# source tree is not there (services/node.hpp default_qos_file). Used by the Dockerfile's run image.
include(GNUInstallDirs)
foreach(exe cdcr-plant cdcr-motor-bridge cdcr-imu-estimator cdcr-controller cdcr-supervisor cdcr-recorder
            cdcr-launch cdcr-sim cdcr-bench cdcr-dds-latency cdcr-imu-driver cdcr-mti-emulator
            cdcr-motor-tool cdcr-innfos-emulator)
  if(TARGET ${exe})
    install(TARGETS ${exe} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
install(DIRECTORY deploy/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cdcr USE_SOURCE_PERMISSIONS)
# share/cdcr/deploy -> . : the launch files' source-tree paths (--config deploy/config/...) resolve
# from the working directory share/cdcr (the systemd units', the container's).
install(CODE "execute_process(COMMAND \${CMAKE_COMMAND} -E create_symlink .
  \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/cdcr/deploy\")")
