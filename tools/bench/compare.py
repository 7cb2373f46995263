#!/usr/bin/env python3
"""Prints one Markdown table of several `cdcr-bench --json` runs side by side (docs/performance.md).

Usage: tools/bench/compare.py LABEL=FILE.json [LABEL=FILE.json ...]
Every figure is read from the files; a missing one prints as "-".
"""
import json
import sys


def get(d, *path):
    for p in path:
        if not isinstance(d, dict) or p not in d or d[p] is None:
            return None
        d = d[p]
    return d


def fmt(v, digits=0):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:,.{digits}f}".replace(",", " ")
    return f"{v:,}".replace(",", " ")


def main(argv):
    if len(argv) < 2 or any("=" not in a for a in argv[1:]):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    runs = []
    for arg in argv[1:]:
        label, path = arg.split("=", 1)
        try:
            with open(path) as f:
                runs.append((label, json.load(f)))
        except (OSError, json.JSONDecodeError) as e:
            print(f"{path}: {e}", file=sys.stderr)
            return 2

    def cycles(j):
        return get(j, "loop", "cycles")

    def share(j, key):
        n, c = get(j, "loop", key), cycles(j)
        return None if n is None or not c else 100.0 * n / c

    def age_shares(j):
        ages, failsafe = get(j, "loop", "steps_by_command_age"), get(j, "loop", "steps_on_failsafe_command")
        if ages is None:
            return "-"
        total = sum(ages) + (failsafe or 0)
        return " / ".join(fmt(100.0 * a / total, 1) for a in ages) if total else "-"

    def beyond(j):
        n, ages = get(j, "loop", "steps_beyond_pipeline_delay"), get(j, "loop", "steps_by_command_age")
        if n is None or ages is None:
            return "-"
        total = sum(ages) + (get(j, "loop", "steps_on_failsafe_command") or 0)
        return f"{fmt(100.0 * n / total, 3) if total else '-'} ({get(j, 'loop', 'pipeline_delay_cycles')})"

    rows = [
        ("window s / plant cycles", lambda j: f"{fmt(get(j, 'loop', 'window_s'), 0)} / {fmt(cycles(j))}"),
        ("sample-to-command p50 / p99 us", lambda j: f"{fmt(get(j, 'loop', 'p50_us'))} / {fmt(get(j, 'loop', 'p99_us'))}"),
        ("commands on their own cycle's sample %",
         lambda j: fmt(None if not get(j, 'loop', 'samples') else
                       100.0 * get(j, 'loop', 'commands_same_cycle_sample') / get(j, 'loop', 'samples'), 1)),
        ("raw one hop p50 us", lambda j: fmt(get(j, "raw_one_hop_us", "p50"), 1)),
        ("period p50 / mean us", lambda j: f"{fmt(get(j, 'loop', 'period_p50_us'), 1)} / {fmt(get(j, 'loop', 'period_mean_us'), 1)}"),
        ("1 ms slot missed %", lambda j: fmt(share(j, "deadline_misses"), 1)),
        ("bridge cycles without command %", lambda j: fmt(share(j, "cycles_without_command"), 2)),
        ("plant steps by command age 0 / 1 / 2 / 3+ cycles %", lambda j: age_shares(j)),
        ("steps beyond the pipeline delay (cycles) %", lambda j: beyond(j)),
        ("fallbacks in the window", lambda j: fmt(get(j, "loop", "fallbacks"))),
        ("switch: missed cycles", lambda j: fmt(get(j, "switch_missed_cycles"))),
        ("kill -9: fallback cycles", lambda j: fmt(get(j, "fallback_cycles"))),
        ("loop processes' CPU ms/s", lambda j: fmt(get(j, "loop", "loop_cpu_ms_per_s") or
                                                   sum(p["cpu_ms_per_s"] for p in (get(j, "loop", "process_load") or {}).values()) or None)),
        ("CPU us per plant cycle", lambda j: fmt(get(j, "loop", "loop_cpu_us_per_cycle"))),
        ("host busy % / load average at start", lambda j: f"{fmt(100.0 * get(j, 'loop', 'host_busy_fraction'), 0) if get(j, 'loop', 'host_busy_fraction') is not None else '-'} / {get(j, 'loop', 'loadavg_start') or '-'}"),
    ]
    print("| | " + " | ".join(label for label, _ in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for name, f in rows:
        print(f"| {name} | " + " | ".join(str(f(j)) for _, j in runs) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
