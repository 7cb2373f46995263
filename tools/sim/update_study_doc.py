#!/usr/bin/env python3
"""Rewrites what docs/study.md quotes from cdcr-sim with what the current build prints: the table
blocks of `--scenario headline|paper|rig`, the comparison table beside the paper's figures, and the
tuning sweep (tools/sim/sweep.sh); and in docs/paper_setting.md, beside it, the output of each
command the page quotes (PAPER_SETTING_COMMANDS).

Usage: tools/sim/update_study_doc.py [--sim build/bin/cdcr-sim] [--doc docs/study.md] [--check]
A block in the page is found by its title line (e.g. "Table I: circle (eq. 35) | water | truth
feedback | control period 0.001 s") and replaced up to the next blank line or code fence. With
--check nothing is written: the exit status is 1 and a diff is printed when the page differs
(ctest cdcr_study_doc). A printed block that the page does not
quote is an error too. The narrative's figures are not touched: they cite commands.
"""
import argparse
import concurrent.futures
import difflib
import json
import os
import subprocess
import sys
import tempfile

# The paper's Tables I-II (mean, cm) and the peaks read off its Figs. 6-11 (cm), for the side-by-side.
PAPER = {  # trajectory -> metric -> (ANN-FNITSMC, FNITSMC, TSMC)
    "circle": {"mean": ("0.1093", "0.1437", "0.1846"), "peak": ("~0.8", "~1.1", "~1.8")},
    "spiral": {"mean": ("0.1119", "0.1201", "0.1795"), "peak": ("0.2", "0.5", "0.7")},
}
COMPARISON_HEADER = ("| trajectory, metric | paper ANN-FNITSMC | paper FNITSMC | paper TSMC | ours ANN-FNITSMC "
                     "| ours FNITSMC | ours TSMC | ours PID |")
CONTROLLERS = ("ann-fnitsmc", "fnitsmc", "tsmc", "pid")


def run_sim(sim, scenario):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "r.json")
        out = subprocess.run([sim, "--scenario", scenario, "--no-progress", "--json", path], check=True,
                             capture_output=True, text=True).stdout
        return out, json.load(open(path))["runs"]


def comparison_rows(runs_by_setting):
    rows = [COMPARISON_HEADER, "|---|---|---|---|---|---|---|---|"]
    for trajectory in ("circle", "spiral"):
        for setting, runs in runs_by_setting:
            for metric, key in (("mean", "mean_abs_error_cm"), ("peak", "peak_error_cm")):
                ours = {r["controller"]: r[key] for r in runs if r["trajectory"] == trajectory}
                cells = list(PAPER[trajectory][metric]) + [f"{ours[c]:.4f}" for c in CONTROLLERS]
                rows.append(f"| {trajectory} {metric} (cm), ours {setting} | " + " | ".join(cells) + " |")
    return rows


def replace_block(lines, new):
    starts = [i for i, l in enumerate(lines) if l.rstrip() == new[0]]
    for start in starts:
        end = start
        while end < len(lines) and lines[end].strip() and not lines[end].startswith("```"):
            end += 1
        lines[start:end] = new
    return bool(starts)


# docs/paper_setting.md: the code block after each of these command lines is that command's stdout
# (without the RBF/BPNN block and the timing line, which the page leaves out).
PAPER_SETTING_COMMANDS = (
    ["--plant", "nominal", "--scenario", "paper", "--no-progress"],
    ["--config", "deploy/config/plant_paper_steel.yaml", "--scenario", "paper", "--no-progress"],
    ["--config", "deploy/config/plant_paper_steel.yaml", "--scenario", "headline", "--no-progress"],
)


def update_command_blocks(outputs, lines, commands):
    """Replaces the fenced block after each `build/bin/cdcr-sim ARGS` line with that command's output
    (`outputs`, in the order of `commands`); returns the commands not found."""
    missing = []
    for args, out in zip(commands, outputs):
        marker = "`build/bin/cdcr-sim " + " ".join(args) + "`"
        at = next((i for i, l in enumerate(lines) if l.startswith(marker)), None)
        if at is None:
            missing.append(marker)
            continue
        start = next(i for i in range(at + 1, len(lines)) if lines[i].startswith("```"))
        end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("```"))
        blocks = [b.strip("\n") for b in out.split("\n\n")]
        kept = [b for b in blocks if b and not b.startswith("RBF vs BPNN") and " runs in " not in b]
        lines[start + 1:end] = [l.rstrip() for l in "\n\n".join(kept).split("\n")]
    return missing


def check_or_write(path, text, lines, check):
    updated = "\n".join(lines)
    if check:
        diff = list(difflib.unified_diff(text.split("\n"), lines, path, "cdcr-sim now", lineterm=""))
        print("\n".join(diff) if diff else f"ok: {path} quotes what cdcr-sim prints")
        return not diff
    if updated != text:
        open(path, "w").write(updated)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim", default="build/bin/cdcr-sim")
    ap.add_argument("--doc", default="docs/study.md")
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 with a diff when the page differs")
    args = ap.parse_args()
    text = open(args.doc).read()
    lines = text.split("\n")
    missing = []
    settings = []
    root = os.path.dirname(os.path.dirname(os.path.abspath(args.doc)))
    sweep_sh = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sweep.sh")
    scenarios = (("headline", "water 1 kHz"), ("paper", "air 0.05 s"), ("rig", None))
    # The runs are independent and each single-threaded: all of them at once, one per core, the
    # longest (the sweep) first; the page is then rewritten in its own order.
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        sweep_job = pool.submit(lambda: subprocess.run(["bash", sweep_sh, args.sim], check=True, capture_output=True,
                                                       text=True).stdout)
        scenario_jobs = [pool.submit(run_sim, args.sim, scenario) for scenario, _ in scenarios]
        command_jobs = [pool.submit(lambda a=a: subprocess.run([args.sim] + a, check=True, capture_output=True,
                                                               text=True, cwd=root).stdout)
                        for a in PAPER_SETTING_COMMANDS]
        scenario_results = [job.result() for job in scenario_jobs]
        command_outputs = [job.result() for job in command_jobs]
        sweep = sweep_job.result().strip("\n")
    for (scenario, setting), (out, runs) in zip(scenarios, scenario_results):
        if setting:
            settings.append((setting, runs))
        for block in (b.strip("\n") for b in out.split("\n\n")):
            if block.startswith(("Table ", "RBF vs BPNN")):
                new = [l.rstrip() for l in block.split("\n")]
                if not replace_block(lines, new):
                    missing.append(f"{scenario}: {new[0]}")
    if not replace_block(lines, [l.rstrip() for l in sweep.split("\n")]):
        missing.append("the output of tools/sim/sweep.sh")
    if not replace_block(lines, comparison_rows(settings)):
        missing.append("the comparison table (" + COMPARISON_HEADER[:40] + "...)")
    paper_doc = os.path.join(os.path.dirname(os.path.abspath(args.doc)), "paper_setting.md")
    paper_text = open(paper_doc).read()
    paper_lines = paper_text.split("\n")
    missing += [f"{paper_doc}: {m}" for m in update_command_blocks(command_outputs, paper_lines, PAPER_SETTING_COMMANDS)]
    for m in missing:
        print(f"{args.doc} does not quote: {m}")
    same = check_or_write(args.doc, text, lines, args.check)
    same = check_or_write(paper_doc, paper_text, paper_lines, args.check) and same
    if args.check:
        return 1 if not same or missing else 0
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
