#!/usr/bin/env bash
# The "run" service of docker-compose.yml: the script of deploy/launch/sim_demo.yaml against the
# services of the other containers. Waits until the supervisor is idle, runs the paper's circle from
# cycle 3000, switches to ann-b at trajectory time 2.5 s, waits for the hold, prints the status. Its
# exit ends `docker-compose up --abort-on-container-exit`, which stops the recorder (SIGTERM: it
# closes the recording); the report service then prints the table (deploy/compose/run_sim.sh).
#
#   run_circle.sh [--help]
# Exit codes: 0 done; otherwise the exit code of the step that failed (3 no answer, 4 refused, 124
# the step's own timeout), after its last attempt.
set -euo pipefail

usage() {
  sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
}
case "${1:-}" in
  -h|--help) usage; exit 0 ;;
  "") ;;
  *) echo "run_circle.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
esac

# step ATTEMPTS RETRY_DELAY_S TIMEOUT_S ARGV...: runs ARGV until it exits 0, at most ATTEMPTS times,
# each attempt killed after TIMEOUT_S (as a launch file's `run` step with attempts/timeout_s).
step() {
  local attempts=$1 delay_s=$2 timeout_s=$3
  shift 3
  local rc=0 i
  for ((i = 1; i <= attempts; ++i)); do
    echo "run_circle: $* (attempt $i/$attempts)"
    rc=0
    timeout "$timeout_s" "$@" || rc=$?
    ((rc == 0)) && return 0
    ((i < attempts)) && sleep "$delay_s"
  done
  echo "run_circle: '$*' failed with exit code $rc after $attempts attempt(s)" >&2
  exit "$rc"
}

# The containers start in any order: the first wait also covers a supervisor not yet up (exit 3).
step 10 1 30 cdcr-supervisor wait --state idle --timeout-s 20
# Refused (exit 4) until the estimator's first valid tip_state reached the supervisor: again.
step 40 0.25 20 cdcr-supervisor run circle --at-cycle 3000 --timeout-s 10
# Refused (exit 4) while the supervisor has seen fewer than two cycles: again.
step 20 0.25 310 cdcr-supervisor switch ann-b --at-s 2.5 --timeout-s 60 --switch-wait-s 300
step 1 0 310 cdcr-supervisor wait --state hold --timeout-s 300
step 1 0 60 cdcr-supervisor status
echo "run_circle: done; stopping the system closes the recording"
