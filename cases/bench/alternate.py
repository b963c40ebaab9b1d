#!/usr/bin/env python3
"""Builds side by side: each build runs the same case in turn, round after round, so that a
shared, noisy host slows every build alike (docs/performance.md, "The piling benchmark").

    cases/bench/alternate.py CASE BUILD [BUILD ...]                  # 3 rounds, 1 thread
    cases/bench/alternate.py --threads 2 --rounds 4 CASE OLD NEW
    cases/bench/alternate.py --duration "1.0 s" CASE OLD NEW         # a shortened copy of CASE

BUILD is a path to a `repose` binary (build an old commit with
`git archive COMMIT | tar -x -C /tmp/old && CARGO_TARGET_DIR=/tmp/old/target cargo build --release
-p repose --bin repose`). With `--duration`, the case is copied with that `simulation.duration`
and a `states.csv` every 0.05 s, and the script says whether every build wrote the same bytes
(the bitwise check of a change meant to keep the results). Each run prints one line (wall and
user seconds, steps, and the `stage_times` of its summary.json); a table of each build's range
per stage follows. Runs go to OUT (default: a new folder under /tmp).
"""

import argparse
import filecmp
import json
import os
import re
import subprocess
import sys
import tempfile
import time



def span(xs):
    """A build's range over its rounds."""
    return f"{min(xs):.2f}–{max(xs):.2f}" if len(xs) > 1 else f"{xs[0]:.2f}"


def shortened(case, duration, out):
    """A copy of `case` (in its own folder, so relative paths hold) ending at `duration`, with
    states output."""
    with open(case) as f:
        text = f.read()
    text, n = re.subn(r'(?m)^duration\s*=\s*"[^"]*"', f'duration = "{duration}"', text)
    if n != 1:
        sys.exit(f"alternate.py: {case} has no single `duration = \"...\"` line to shorten")
    if re.search(r"(?m)^\[output\]", text):
        sys.exit(f"alternate.py: {case} has an [output] table; --duration adds its own")
    text += '\n[output]\nstates = { every = "0.05 s" }\n'
    path = os.path.join(os.path.dirname(os.path.abspath(case)), f".alternate-{os.getpid()}.toml")
    with open(path, "w") as f:
        f.write(text)
    return path


def run(build, case, out, threads):
    start = time.monotonic()
    before = os.times()
    proc = subprocess.run(
        [build, "run", case, "--out", out, "--threads", str(threads), "-q"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    wall = time.monotonic() - start
    after = os.times()
    user = after.children_user - before.children_user
    if proc.returncode != 0:
        sys.exit(f"alternate.py: {build} exited with {proc.returncode}:\n{proc.stderr}")
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    return wall, user, summary


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case")
    p.add_argument("builds", nargs="+")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--duration", help='shorten the case to this simulated time, e.g. "1.0 s"')
    p.add_argument("--out", help="folder for the runs (default: a new one under /tmp)")
    a = p.parse_args()
    for b in a.builds:
        if not os.access(b, os.X_OK):
            sys.exit(f"alternate.py: {b} is not an executable repose build")
    out = a.out or tempfile.mkdtemp(prefix="repose-alternate-")
    case = shortened(a.case, a.duration, out) if a.duration else a.case
    # Builds are told apart by their place on the command line (b0, b1, ...) and their path.
    names = [f"b{k}" for k in range(len(a.builds))]
    for name, build in zip(names, a.builds):
        print(f"{name} = {build}")
    results = {n: [] for n in names}
    try:
        for r in range(1, a.rounds + 1):
            for name, build in zip(names, a.builds):
                folder = os.path.join(out, f"{name}-t{a.threads}-r{r}")
                wall, user, s = run(build, case, folder, a.threads)
                st = s.get("stage_times", {})
                results[name].append((wall, user, s.get("steps"), st, folder))
                # The stages each build's summary names, in its order (older builds may lack some).
                stages = " ".join(f"{k}={v:.2f}" for k, v in st.items())
                load = open("/proc/loadavg").read().split()[0] if os.path.exists("/proc/loadavg") else "?"
                print(f"{name} round {r}: wall {wall:.2f} s, user {user:.2f} s, steps {s.get('steps')}, {stages}, load {load}", flush=True)
    finally:
        if a.duration:
            os.remove(case)
    stage_names = list(dict.fromkeys(k for rows in results.values() for *_, st, _ in rows for k in st))
    print("\nbuild | wall [s] | " + " | ".join(stage_names) + " | steps")
    for name in names:
        rows = results[name]
        cells = [span([w for w, *_ in rows])]
        cells += [span([st.get(k, 0.0) for _, _, _, st, _ in rows]) for k in stage_names]
        print(f"{name} | " + " | ".join(cells) + f" | {rows[0][2]}")
    if a.duration:
        states = [os.path.join(rows[-1][4], "states.csv") for rows in results.values()]
        same = all(filecmp.cmp(states[0], s, shallow=False) for s in states[1:])
        print("\nstates.csv: " + ("the same bytes for every build" if same else "DIFFERENT between builds"))
    print(f"runs in {out}")


if __name__ == "__main__":
    main()
