#!/usr/bin/env bash
# Installs one side of the two-host CDCR system as a systemd service (docs/deployment.md, "systemd"):
#   1. cmake --install BUILD --prefix PREFIX   the executables (PREFIX/bin) and deploy/ (PREFIX/share/cdcr)
#   2. SYSCONFDIR/cdcr/hosts/{rig,workstation}.xml   deploy/hosts/make_host_profiles.sh with the addresses
#   3. SYSCONFDIR/cdcr/ROLE.env                 from deploy/systemd/ROLE.env (kept if it exists)
#   4. UNITDIR/cdcr-ROLE.service                 from deploy/systemd/cdcr-ROLE.service (paths rewritten)
#   5. the system user the service runs as (--user, default cdcr), unless it exists
#   6. systemd-analyze verify on the installed unit, when systemd-analyze is there
# It does not start anything: `systemctl daemon-reload && systemctl enable --now cdcr-ROLE` does
# (printed at the end; --enable runs it).
set -euo pipefail

readonly script_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
readonly source_dir="$(cd "${script_dir}/../.." && pwd)"

role=""
prefix="/usr/local"
sysconfdir="/etc"
unitdir="/etc/systemd/system"
build_dir="${source_dir}/build"
user="cdcr"
host_args=()
dry_run=0
force=0
enable=0
hardware=0

usage() {
  cat <<EOF
Usage: $(basename "$0") --role rig|workstation [options]

Installs the executables, the deploy/ files, this host's Fast DDS profiles, its environment file
and the systemd unit cdcr-ROLE.service (docs/deployment.md, "systemd"). Run as root (or with
--dry-run). Nothing is started unless --enable.

Options:
  --role R               rig (cdcr-rig.service: discovery server, plant, bridge, estimator) or
                         workstation (cdcr-workstation.service: controllers, supervisor, recorder)
  --prefix DIR           install prefix (default ${prefix}): DIR/bin, DIR/share/cdcr
  --sysconfdir DIR       configuration root (default ${sysconfdir}): DIR/cdcr/ROLE.env, DIR/cdcr/hosts/
  --unitdir DIR          systemd unit folder (default ${unitdir})
  --build-dir DIR        the configured and built tree to install from (default ${build_dir})
  --rig-ip A             the rig computer's address (default: make_host_profiles.sh's lab default)
  --workstation-ip B     the workstation's address (default: make_host_profiles.sh's lab default)
  --user NAME            system user the service runs as (default ${user}; created if absent)
  --hardware             rig only: the real drives and MTi (launch/rig_hardware.yaml) and no automatic
                         restart, as the drop-in cdcr-rig.service.d/hardware.conf (docs/hardware.md)
  --force                overwrite an existing environment file
  --enable               then systemctl daemon-reload and enable --now the unit
  --dry-run              print every action, change nothing
  -h, --help             this text

Exit codes: 0 installed (or printed), 2 bad option or missing input, 1 a step failed.
EOF
}

die_usage() {
  echo "install.sh: $*" >&2
  echo "install.sh: see --help" >&2
  exit 2
}
die() {
  echo "install.sh: $*" >&2
  exit 1
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --role) [[ $# -ge 2 ]] || die_usage "--role needs rig or workstation"; role="$2"; shift 2 ;;
    --prefix) [[ $# -ge 2 ]] || die_usage "--prefix needs a folder"; prefix="$2"; shift 2 ;;
    --sysconfdir) [[ $# -ge 2 ]] || die_usage "--sysconfdir needs a folder"; sysconfdir="$2"; shift 2 ;;
    --unitdir) [[ $# -ge 2 ]] || die_usage "--unitdir needs a folder"; unitdir="$2"; shift 2 ;;
    --build-dir) [[ $# -ge 2 ]] || die_usage "--build-dir needs a folder"; build_dir="$2"; shift 2 ;;
    --rig-ip|--workstation-ip)
      [[ $# -ge 2 ]] || die_usage "$1 needs an address"; host_args+=("$1" "$2"); shift 2 ;;
    --user) [[ $# -ge 2 ]] || die_usage "--user needs a name"; user="$2"; shift 2 ;;
    --force) force=1; shift ;;
    --hardware) hardware=1; shift ;;
    --enable) enable=1; shift ;;
    --dry-run) dry_run=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die_usage "unknown option '$1'" ;;
  esac
done

case "${role}" in
  rig|workstation) ;;
  "") die_usage "--role is required (rig or workstation)" ;;
  *) die_usage "--role '${role}' is neither rig nor workstation" ;;
esac
[[ ${hardware} == 0 || "${role}" == rig ]] || die_usage "--hardware is for --role rig (the drives are on the rig computer)"
for dir_var in prefix sysconfdir unitdir; do
  [[ "${!dir_var}" == /* ]] || die_usage "--${dir_var} '${!dir_var}' is not an absolute path"
done
[[ "${user}" =~ ^[a-z_][a-z0-9_-]*$ ]] || die_usage "--user '${user}' is not a valid user name"
[[ -f "${build_dir}/CMakeCache.txt" ]] ||
  die_usage "--build-dir '${build_dir}' is not a configured build tree (no CMakeCache.txt; run tools/setup.sh)"
for exe in cdcr-launch cdcr-plant cdcr-motor-bridge cdcr-imu-estimator cdcr-controller cdcr-supervisor cdcr-recorder; do
  [[ -x "${build_dir}/bin/${exe}" ]] || die_usage "'${build_dir}/bin/${exe}' is not built (cmake --build ${build_dir})"
done
if [[ "${role}" == rig ]] && ! command -v fast-discovery-server > /dev/null; then
  die_usage "fast-discovery-server is not installed (Debian package fastdds-tools; tools/setup.sh installs it)"
fi
if [[ ${dry_run} == 0 && $(id -u) -ne 0 ]]; then
  die_usage "run as root (it writes ${prefix}, ${sysconfdir}/cdcr and ${unitdir}), or with --dry-run"
fi

# run CMD...: executes it, or prints it under --dry-run.
run() {
  if [[ ${dry_run} == 1 ]]; then
    printf '[dry-run]'
    printf ' %q' "$@"
    printf '\n'
  else
    "$@" || die "failed: $*"
  fi
}
# render SRC DST: the unit or env file with the default paths replaced by this install's.
render() {
  local src="$1" dst="$2"
  if [[ ${dry_run} == 1 ]]; then
    echo "[dry-run] render ${src} -> ${dst} (/usr/local -> ${prefix}, /etc/cdcr -> ${sysconfdir}/cdcr, User ${user})"
    return
  fi
  sed -e "s#/usr/local/#${prefix%/}/#g" -e "s#/etc/cdcr/#${sysconfdir%/}/cdcr/#g" \
      -e "s#^User=cdcr\$#User=${user}#" -e "s#^Group=cdcr\$#Group=${user}#" "${src}" > "${dst}.tmp" ||
    die "cannot write ${dst}"
  mv "${dst}.tmp" "${dst}"
}

readonly conf_dir="${sysconfdir%/}/cdcr"
readonly unit="cdcr-${role}.service"

echo "install.sh: ${role} side: prefix ${prefix}, configuration ${conf_dir}, unit ${unitdir}/${unit}"
run cmake --install "${build_dir}" --prefix "${prefix}"
run mkdir -p "${conf_dir}/hosts" "${unitdir}"
run "${source_dir}/deploy/hosts/make_host_profiles.sh" --out "${conf_dir}/hosts" "${host_args[@]}"

env_file="${conf_dir}/${role}.env"
if [[ -e "${env_file}" && ${force} == 0 ]]; then
  echo "install.sh: keeping ${env_file} (--force replaces it)"
else
  render "${script_dir}/${role}.env" "${env_file}"
fi
render "${script_dir}/${unit}" "${unitdir}/${unit}"
if [[ ${hardware} == 1 ]]; then
  run mkdir -p "${unitdir}/${unit}.d"
  render "${script_dir}/cdcr-rig-hardware.conf" "${unitdir}/${unit}.d/hardware.conf"
fi

if id -u "${user}" > /dev/null 2>&1; then
  echo "install.sh: user ${user} exists"
else
  run useradd --system --no-create-home --home-dir /nonexistent --shell /usr/sbin/nologin "${user}"
fi

if command -v systemd-analyze > /dev/null; then
  if [[ ${dry_run} == 1 ]]; then
    echo "[dry-run] systemd-analyze verify ${unitdir}/${unit}"
  else
    # verify also checks that ExecStart's executable exists, which step 1 installed.
    systemd-analyze verify "${unitdir}/${unit}" || die "systemd-analyze verify ${unitdir}/${unit} failed"
    echo "install.sh: systemd-analyze verify ${unit}: ok"
  fi
else
  echo "install.sh: systemd-analyze not found: the unit was not verified"
fi

if [[ ${enable} == 1 ]]; then
  run systemctl daemon-reload
  run systemctl enable --now "${unit}"
else
  echo "install.sh: done. Start it with: systemctl daemon-reload && systemctl enable --now ${unit}"
fi
