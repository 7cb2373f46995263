#!/usr/bin/env bash
# Runs the containerised simulation (docker-compose.yml at the project root) and collects its
# recording: builds the image, starts one container per process, runs the circle with the switch
# to ann-b (the "run" service), stops everything once it ended, then prints the tracking table of
# the recording with cdcr-sim (the "report" service) and removes the containers.
#
#   deploy/compose/run_sim.sh [--clock lockstep|wall] [--domain D] [--name NAME] [--no-build]
#
#   --clock    lockstep (default: deterministic) or wall (real time, 1 kHz)
#   --domain   DDS domain id 0..232 (default 0; another value keeps it apart from other systems)
#   --name     the recording's folder: ./cdcr-logs/NAME/recording.mcap (default compose-<UTC time>)
#   --no-build use the image as it is (cdcr:latest, or CDCR_IMAGE)
#
# Needs docker-compose (Debian: apt-get install docker-compose; tools/setup.sh installs it) and a
# running Docker engine. Exit codes: 0 done; 2 bad argument; 3 docker-compose missing; otherwise
# the exit code of the run service (the failed step's) or of the report.
set -euo pipefail

usage() {
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'
}

clock=lockstep
domain=0
name="compose-$(date -u +%Y%m%d-%H%M%S)"
build=(--build)
while (($#)); do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --clock)
      [[ $# -ge 2 ]] || { echo "run_sim.sh: --clock needs a value (lockstep or wall)" >&2; exit 2; }
      clock=$2; shift 2 ;;
    --domain)
      [[ $# -ge 2 ]] || { echo "run_sim.sh: --domain needs a value (0..232)" >&2; exit 2; }
      domain=$2; shift 2 ;;
    --name)
      [[ $# -ge 2 ]] || { echo "run_sim.sh: --name needs a value" >&2; exit 2; }
      name=$2; shift 2 ;;
    --no-build) build=(); shift ;;
    *) echo "run_sim.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$clock" in
  lockstep|wall) ;;
  *) echo "run_sim.sh: --clock '$clock' is neither 'lockstep' nor 'wall'" >&2; exit 2 ;;
esac
if ! [[ "$domain" =~ ^[0-9]+$ ]] || ((10#$domain > 232)); then
  echo "run_sim.sh: --domain '$domain' is not a domain id in 0..232" >&2; exit 2
fi
if ! [[ "$name" =~ ^[A-Za-z0-9._-]+$ ]]; then
  echo "run_sim.sh: --name '$name' may only hold letters, digits, '.', '_' and '-'" >&2; exit 2
fi
if ! command -v docker-compose >/dev/null; then
  echo "run_sim.sh: docker-compose not found (tools/setup.sh installs it: apt-get install docker-compose)" >&2
  exit 3
fi

cd "$(dirname "$0")/../.."
# Created here, owned by the caller: a directory Docker creates for a bind mount is root's, and the
# services run as CDCR_UID, not root.
mkdir -p "cdcr-logs/$name"
export CDCR_CLOCK=$clock CDCR_DOMAIN=$((10#$domain)) CDCR_RUN=$name
export CDCR_UID="${CDCR_UID:-$(id -u)}" CDCR_GID="${CDCR_GID:-$(id -g)}"

rc=0
docker-compose up "${build[@]}" --abort-on-container-exit --exit-code-from run || rc=$?
recording="cdcr-logs/$name/recording.mcap"
if [[ -s "$recording" ]]; then
  docker-compose run --rm --no-deps report || { r=$?; ((rc != 0)) || rc=$r; }
else
  echo "run_sim.sh: no recording at $recording (the recorder did not run or wrote nothing)" >&2
  ((rc != 0)) || rc=1
fi
docker-compose down --remove-orphans >/dev/null 2>&1 || true
echo "run_sim.sh: recording $recording; run service exit code $rc"
exit "$rc"
