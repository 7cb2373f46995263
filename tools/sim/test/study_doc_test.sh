#!/usr/bin/env bash
# docs/study.md quotes cdcr-sim's tables: every table block that the three documented scenarios print
# must appear in the page verbatim, so the page cannot drift from the code (regenerate the blocks with
# `build/bin/cdcr-sim --scenario NAME` after a change that moves a number).
set -u
sim="$1"
doc="$2"
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT
fail=0
for scenario in headline paper rig; do
  "$sim" --scenario "$scenario" --no-progress > "$tmp" 2> /dev/null || { echo "FAIL: --scenario $scenario exits non-zero"; fail=1; continue; }
  python3 - "$doc" "$scenario" "$tmp" <<'PY' || fail=1
import sys
doc = open(sys.argv[1]).read()
blocks = [b.strip("\n") for b in open(sys.argv[3]).read().split("\n\n") if b.strip("\n").startswith(("Table ", "RBF vs BPNN"))]
if not blocks:
    print(f"FAIL: {sys.argv[2]}: no table printed"); sys.exit(1)
bad = [b for b in blocks if b.rstrip() not in doc]
for b in bad:
    print(f"FAIL: {sys.argv[2]}: this block is not in {sys.argv[1]}:\n{b}\n")
if not bad:
    print(f"ok: {sys.argv[2]}: {len(blocks)} blocks quoted verbatim")
sys.exit(1 if bad else 0)
PY
done
exit $fail
