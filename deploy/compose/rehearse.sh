#!/usr/bin/env bash
# Runs the services of docker-compose.yml WITHOUT Docker, for machines that have docker-compose but no
# engine (CI, the lab's build machines): what each container would run, as close as a plain host
# allows.
#
#   deploy/compose/rehearse.sh [--build-dir DIR] [--out DIR] [--clock lockstep|wall]
#
#   --build-dir  a built tree of this project (default build/; every installed target built)
#   --out        where the logs, the recording and the report go (default cdcr-logs/rehearse-<UTC time>)
#   --clock      lockstep (default, as the compose file) or wall
#
# 1. The Dockerfile's install step (cmake --install into a staging root, only its executables kept,
#    the deploy -> . link) from the build tree: the image's /usr/local.
# 2. `docker-compose config` (the resolved file, exactly what `up` would use): for every service, its
#    command, environment and working directory, with the image's paths mapped into the staging root
#    and the recording volume to --out.
# 3. Every long-running service as its own process, as the image's user (uid 10001, not root), all in
#    a private network namespace (unshare -n: only loopback; no other DDS system on this host sees
#    them, whatever the domain), then the "run" service in the foreground; then SIGTERM to the others
#    (what `up --abort-on-container-exit` does, 10 s grace), then the "report" service.
#
# Not rehearsed: the image build itself (the packages of its run stage), the containers' own mount,
# PID and user namespaces, and restart policies. Needs root (unshare, setpriv), docker-compose, python3
# with PyYAML (a dependency of Debian's docker-compose).
# Exit codes: 0 the run and the report succeeded; 2 bad argument or missing tool; otherwise the exit
# code of the run service (or of the report).
set -euo pipefail

usage() {
  sed -n '2,26p' "$0" | sed 's/^# \{0,1\}//'
}

root_dir="$(cd "$(dirname "$0")/../.." && pwd)"
build_dir="$root_dir/build"
out_dir="$root_dir/cdcr-logs/rehearse-$(date -u +%Y%m%d-%H%M%S)"
clock=lockstep
inside=0
while (($#)); do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --build-dir|--out|--clock)
      [[ $# -ge 2 ]] || { echo "rehearse.sh: $1 needs a value" >&2; exit 2; }
      case "$1" in
        --build-dir) build_dir=$2 ;;
        --out) out_dir=$2 ;;
        --clock) clock=$2 ;;
      esac
      shift 2 ;;
    --inside-namespace) inside=1; shift ;;  # internal: re-executed under unshare -n
    *) echo "rehearse.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$clock" in
  lockstep|wall) ;;
  *) echo "rehearse.sh: --clock '$clock' is neither 'lockstep' nor 'wall'" >&2; exit 2 ;;
esac

if ((inside == 0)); then
  [[ "$(id -u)" -eq 0 ]] || { echo "rehearse.sh: needs root (unshare -n, setpriv)" >&2; exit 2; }
  for tool in docker-compose unshare setpriv ip python3 cmake; do
    command -v "$tool" >/dev/null || { echo "rehearse.sh: '$tool' not found" >&2; exit 2; }
  done
  python3 -c 'import yaml' 2>/dev/null || { echo "rehearse.sh: python3 has no PyYAML (apt-get install python3-yaml)" >&2; exit 2; }
  [[ -f "$build_dir/CMakeCache.txt" ]] || { echo "rehearse.sh: --build-dir '$build_dir' is not a configured build tree" >&2; exit 2; }
  build_dir="$(cd "$build_dir" && pwd)"
  mkdir -p "$out_dir"
  out_dir="$(cd "$out_dir" && pwd)"
  exec unshare -n -- "$0" --inside-namespace --build-dir "$build_dir" --out "$out_dir" --clock "$clock"
fi

ip link set lo up
stage="$out_dir/stage"
prefix=/usr/local
volume=/var/lib/cdcr/logs  # the recording volume's target in docker-compose.yml
uid=10001 gid=10001        # the image's user (Dockerfile)

# 1. The Dockerfile's install step (its build stage's second RUN).
executables=$(sed -n 's/^ARG CDCR_EXECUTABLES="\(.*\)"$/\1/p' "$root_dir/Dockerfile")
[[ -n "$executables" ]] || { echo "rehearse.sh: no ARG CDCR_EXECUTABLES in the Dockerfile" >&2; exit 2; }
share="$stage$prefix/share/cdcr"
rm -rf "$stage"
DESTDIR="$stage" cmake --install "$build_dir" --prefix "$prefix" >"$out_dir/install.log" ||
  { echo "rehearse.sh: cmake --install failed (is every installed target built? see $out_dir/install.log)" >&2; exit 2; }
for file in "$stage$prefix"/bin/*; do
  case " $executables " in *" ${file##*/} "*) ;; *) rm -f "$file" ;; esac
done
for exe in $executables; do
  [[ -x "$stage$prefix/bin/$exe" ]] || { echo "rehearse.sh: cmake --install did not install '$exe'" >&2; exit 2; }
done
[[ -f "$share/qos/cdcr_qos.xml" ]] || { echo "rehearse.sh: no $share/qos/cdcr_qos.xml installed" >&2; exit 2; }
[[ -L "$share/deploy" ]] || { echo "rehearse.sh: no $share/deploy -> . link installed" >&2; exit 2; }
chown "$uid:$gid" "$out_dir"

# 2. The resolved compose file, as shell arrays (container paths mapped).
CDCR_CLOCK=$clock CDCR_DOMAIN=0 CDCR_RUN=rehearse \
  docker-compose --project-directory "$root_dir" -f "$root_dir/docker-compose.yml" --profile report config \
  >"$out_dir/compose-config.yml"
python3 - "$out_dir/compose-config.yml" "$stage" "$volume" "$out_dir" >"$out_dir/services.sh" <<'EOF'
import shlex, sys, yaml
config_file, stage, volume, out = sys.argv[1:]
def mapped(text):
    text = str(text)
    if text.startswith(volume):
        return out + text[len(volume):]
    if text.startswith("/usr/local"):
        return stage + text
    return text
services = yaml.safe_load(open(config_file))["services"]
print("services=(%s)" % " ".join(shlex.quote(n) for n in services))
for i, (name, s) in enumerate(services.items()):
    env = ["PATH=%s/usr/local/bin:/usr/bin:/bin" % stage, "HOME=/nonexistent"]
    env += ["%s=%s" % (k, mapped(v)) for k, v in (s.get("environment") or {}).items()]
    print("cmd_%d=(%s)" % (i, " ".join(shlex.quote(mapped(a)) for a in s["command"])))
    print("env_%d=(%s)" % (i, " ".join(shlex.quote(e) for e in env)))
    print("cwd_%d=%s" % (i, shlex.quote(mapped(s.get("working_dir", "/")))))
EOF
services=()  # set by services.sh, with cmd_I, env_I, cwd_I per service I
# shellcheck source=/dev/null
source "$out_dir/services.sh"

# start INDEX: becomes the service's command (exec: call it in a subshell or as a background job,
# whose pid is then the service's), as the image's user, in its working directory.
start() {
  local i=$1 cmd env cwd
  cmd="cmd_${i}[@]" env="env_${i}[@]" cwd="cwd_${i}"
  cd "${!cwd}"
  exec setpriv --reuid "$uid" --regid "$gid" --clear-groups env -i "${!env}" "${!cmd}"
}

# 3. The services, then run, then stop, then report.
declare -A pids=()
run_index=-1 report_index=-1
for i in "${!services[@]}"; do
  case "${services[$i]}" in
    run) run_index=$i ;;
    report) report_index=$i ;;
    *) start "$i" >"$out_dir/${services[$i]}.log" 2>&1 & pids[${services[$i]}]=$! ;;
  esac
done
((run_index >= 0 && report_index >= 0)) || { echo "rehearse.sh: no run or report service" >&2; exit 2; }
echo "rehearse: started ${!pids[*]}; running the run service (log $out_dir/run.log)"
rc=0
(start "$run_index") >"$out_dir/run.log" 2>&1 || rc=$?
echo "rehearse: run service exit code $rc"
for name in "${!pids[@]}"; do
  if ! kill -0 "${pids[$name]}" 2>/dev/null; then
    echo "rehearse: $name had already ended" >&2
  fi
  kill -TERM "${pids[$name]}" 2>/dev/null || true
done
deadline=$((SECONDS + 10))
for name in "${!pids[@]}"; do
  while kill -0 "${pids[$name]}" 2>/dev/null && ((SECONDS < deadline)); do sleep 0.1; done
  kill -KILL "${pids[$name]}" 2>/dev/null || true
  code=0
  wait "${pids[$name]}" || code=$?
  echo "rehearse: $name exit code $code"
done
report_rc=0
(start "$report_index") >"$out_dir/report.txt" 2>&1 || report_rc=$?
cat "$out_dir/report.txt"
echo "rehearse: report exit code $report_rc; logs, recording and report in $out_dir"
((rc != 0)) || rc=$report_rc
exit "$rc"
