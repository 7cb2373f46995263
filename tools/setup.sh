#!/usr/bin/env bash
# Installs the Debian 12 packages the project builds and runs with (skipping what is present),
# then configures and builds the default tree in build/. Safe to run again.
#   tools/setup.sh            install + build
#   tools/setup.sh --no-build install only
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libspdlog-dev libfmt-dev libgtest-dev libgmock-dev libbenchmark-dev
  libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  gnuplot-nox
  libfastrtps-dev fastddsgen fastdds-tools
  docker-compose
  openssl iproute2
  python3                    # the study and CLI tests check JSON and the docs with it
  clang libclang-rt-14-dev   # the Xbus parser's libFuzzer run (hardware/xbus/fuzz)
  libzstd-dev                # MCAP recordings' chunk compression (recorder/mcap.hpp)
  nodejs                     # tests/mcap: the MCAP format's reference reader (@mcap/core, npm)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} packages present"
fi

# The npm packages of tests/mcap (pinned by its package-lock.json), for the MCAP writer's test.
if [ ! -d tests/mcap/node_modules ] || [ tests/mcap/package-lock.json -nt tests/mcap/node_modules ]; then
  echo "setup: npm ci in tests/mcap"
  (cd tests/mcap && npm ci --no-audit --no-fund --loglevel=error)
fi

[ "${1:-}" = "--no-build" ] && exit 0
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build
