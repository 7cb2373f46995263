# ctest cdcr_bench_quick: runs `cdcr-bench --quick --json JSON` and asserts that the summary holds
# every key of issue 5 (and docs/performance.md) with a finite number. Not the targets: the figures of
# a shared 2-core machine are noisy; docs/performance.md holds the full run's figures.
#   cmake -DBENCH=path/cdcr-bench -DJSON=out.json -DWORK_DIR=dir -P check_bench_json.cmake
foreach(var BENCH JSON WORK_DIR)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "check_bench_json.cmake: -D${var}=... is required")
  endif()
endforeach()
file(REMOVE "${JSON}")
# SCHED_FIFO when this user may use it: on a loaded machine (other builds and tests at the same
# priority) the loop at normal priority falls into failsafe within seconds and the switch and the
# kill cannot be measured (docs/performance.md); the keys must be there either way.
set(rt_args "")
execute_process(COMMAND chrt -f 20 true RESULT_VARIABLE chrt_rc OUTPUT_QUIET ERROR_QUIET)
if(chrt_rc EQUAL 0)
  set(rt_args --rt-priority 20)
  message(STATUS "chrt -f works here: the loop runs with --rt-priority 20")
endif()
execute_process(COMMAND "${BENCH}" --quick --json "${JSON}" --domain 81 --work-dir "${WORK_DIR}" ${rt_args}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cdcr-bench --quick exited with '${rc}' (1: a hot path allocated or a measurement failed; "
                      "see its output above and the logs in ${WORK_DIR}/logs)")
endif()
if(NOT EXISTS "${JSON}")
  message(FATAL_ERROR "cdcr-bench wrote no ${JSON}")
endif()
file(READ "${JSON}" summary)

set(keys
  "controller_update_ns tsmc" "controller_update_ns fnitsmc" "controller_update_ns ann-fnitsmc" "controller_update_ns pid"
  "plant_step_us" "plant_step_us_by_disks 6" "plant_step_us_by_disks 12" "plant_step_us_by_disks 24"
  "plant_realtime_factor" "ekf_step_ns" "rbf_forward_adapt_ns"
  "serialize_ns ImuRaw" "serialize_ns MotorRaw" "serialize_ns MotorTorqueCmd" "serialize_ns TipState"
  "serialize_ns MotorState" "serialize_ns Reference" "serialize_ns CableCmd"
  "loop p50_us" "loop p99_us" "loop p999_us" "loop max_us" "loop deadline_misses" "loop period_jitter_us"
  "loop dds_deadline_misses_total" "loop samples"
  "raw_one_hop_us p50" "raw_one_hop_us p99" "path_hops"
  "switch_missed_cycles" "switch cycles_request_to_command" "fallback_cycles" "study_s")
set(bad "")
foreach(key IN LISTS keys)
  string(REPLACE " " ";" path "${key}")
  string(JSON type ERROR_VARIABLE err TYPE "${summary}" ${path})
  if(err OR NOT type STREQUAL "NUMBER")
    list(APPEND bad "${key} (${type}${err})")
  else()
    string(JSON value GET "${summary}" ${path})
    message(STATUS "${key} = ${value}")
  endif()
endforeach()
string(JSON allocated ERROR_VARIABLE err GET "${summary}" allocations_on_hot_paths)
if(err OR NOT allocated STREQUAL "OFF")
  list(APPEND bad "allocations_on_hot_paths = '${allocated}' (expected false)")
endif()
string(JSON samples GET "${summary}" loop samples)
if(samples LESS 1000)
  list(APPEND bad "loop samples = ${samples}: fewer than 1000 commands measured")
endif()
if(bad)
  string(REPLACE ";" "\n  " bad "${bad}")
  message(FATAL_ERROR "${JSON}: keys missing or not finite numbers:\n  ${bad}")
endif()
message(STATUS "${JSON}: every key present and finite")
