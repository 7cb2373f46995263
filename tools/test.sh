#!/usr/bin/env bash
# Sets up (packages + build, see setup.sh) and runs the whole test suite with ctest.
# Extra arguments go to ctest, e.g. tools/test.sh -L unit   or   tools/test.sh -R Plant
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900 "$@"
