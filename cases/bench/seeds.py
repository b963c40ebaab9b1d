#!/usr/bin/env python3
"""The angle of a piling case over seeds, for two or more arms (a case and a build each): the
check that issue 15 asks of any change that alters the bits or the physics (docs/performance.md).

    cases/bench/seeds.py cases/paper/metal-H105.toml:/tmp/old/repose cases/paper/metal-H105.toml:NEW
    cases/bench/seeds.py --seeds 1-10 --jobs 2 CASE_A:BUILD CASE_B:BUILD

Each arm's case is copied once per seed with `seed = S` and without VTK frames, and run with
`repose run COPY --threads 1 -q`; `--jobs` runs go side by side, taken seed by seed, so that the
arms of one seed share the host's conditions. A table of each seed's angle, steps and wall time
follows, then each arm's mean ± SD over the runs that measured an angle, its jams and failures,
and Welch's t-test of each arm against the first (two-sided p). Runs go to OUT (default: a new
folder under /tmp).
"""

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor


def seed_list(text):
    seeds = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        seeds.extend(range(int(a), int(b or a) + 1))
    return seeds


def seeded_copy(case, seed, path):
    """`case` with `seed = S` and no VTK frames, written beside it (relative paths hold)."""
    with open(case) as f:
        text = f.read()
    text, n = re.subn(r"(?m)^seed\s*=\s*\d+", f"seed = {seed}", text)
    if n != 1:
        sys.exit(f"seeds.py: {case} has no single `seed = N` line")
    text = re.sub(r"(?m)^vtk\s*=.*$", "", text)
    with open(path, "w") as f:
        f.write(text)


def run(arm, build, case, seed, out):
    copy = os.path.join(os.path.dirname(os.path.abspath(case)), f".seeds-{os.getpid()}-{arm}-{seed}.toml")
    seeded_copy(case, seed, copy)
    folder = os.path.join(out, f"arm{arm}-seed{seed}")
    start = time.monotonic()
    try:
        proc = subprocess.run(
            [build, "run", copy, "--out", folder, "--threads", "1", "-q"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
    finally:
        os.remove(copy)
    wall = time.monotonic() - start
    row = {"arm": arm, "seed": seed, "wall": wall, "rc": proc.returncode, "angle": None}
    try:
        with open(os.path.join(folder, "summary.json")) as f:
            s = json.load(f)
        row.update(angle=s.get("angle_of_repose_deg"), steps=s.get("steps"), status=s.get("status"))
    except (OSError, ValueError):
        row.update(status=f"no summary (exit {proc.returncode}): {proc.stderr.strip()[-200:]}")
    print(
        f"arm {arm} seed {seed}: {row['angle'] if row['angle'] is not None else '-'}°, "
        f"{row.get('steps')} steps, {wall:.1f} s, {row['status']}",
        flush=True,
    )
    return row


def betacf(a, b, x):
    """Continued fraction of the regularised incomplete beta function (Numerical Recipes 6.4;
    written here because the standard library has no t distribution and one function does not
    justify a dependency on SciPy)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > 1e-300 else 1e-300)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > 1e-300 else 1e-300)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > 1e-300 else 1e-300
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > 1e-300 else 1e-300)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > 1e-300 else 1e-300
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-14:
            break
    return h


def t_two_sided_p(t, df):
    """P(|T| > |t|) for Student's t with `df` degrees of freedom: I_x(df/2, 1/2), x = df/(df + t²)."""
    x = df / (df + t * t)
    if x >= 1.0:
        return 1.0
    a, b = df / 2.0, 0.5
    lbeta = math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)
    front = math.exp(a * math.log(x) + b * math.log1p(-x) - lbeta)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * betacf(a, b, x) / a
    return 1.0 - front * betacf(b, a, 1.0 - x) / b


def welch(xs, ys):
    vx, vy = statistics.variance(xs) / len(xs), statistics.variance(ys) / len(ys)
    t = (statistics.mean(ys) - statistics.mean(xs)) / math.sqrt(vx + vy)
    df = (vx + vy) ** 2 / (vx**2 / (len(xs) - 1) + vy**2 / (len(ys) - 1))
    return t, df, t_two_sided_p(t, df)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("arms", nargs="+", metavar="CASE:BUILD")
    ap.add_argument("--seeds", default="1-10", help="seeds, e.g. 1-10 or 1,3,5 (default 1-10)")
    ap.add_argument("--jobs", type=int, default=2, help="runs side by side (default 2)")
    ap.add_argument("--out", help="folder for the runs (default: a new one under /tmp)")
    args = ap.parse_args()
    arms = []
    for a in args.arms:
        case, sep, build = a.rpartition(":")
        if not sep or not os.path.isfile(case) or not os.access(build, os.X_OK):
            sys.exit(f"seeds.py: {a}: give CASE:BUILD, an existing case file and an executable")
        arms.append((case, os.path.abspath(build)))
    seeds = seed_list(args.seeds)
    out = args.out or tempfile.mkdtemp(prefix="repose-seeds-")
    os.makedirs(out, exist_ok=True)
    for k, (case, build) in enumerate(arms):
        print(f"arm {k} = {case} with {build}")
    jobs = [(k, build, case, s, out) for s in seeds for k, (case, build) in enumerate(arms)]
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(lambda j: run(*j), jobs))
    print()
    print("| seed | " + " | ".join(f"arm {k}: angle | steps | wall [s]" for k in range(len(arms))) + " |")
    print("|---|" + "---|---|---|" * len(arms))
    for s in seeds:
        cells = []
        for k in range(len(arms)):
            r = next(r for r in rows if r["seed"] == s and r["arm"] == k)
            angle = f"{r['angle']:.2f}°" if r["angle"] is not None else (r["status"] or "-")
            cells.append(f"{angle} | {r.get('steps')} | {r['wall']:.1f}")
        print(f"| {s} | " + " | ".join(cells) + " |")
    print()
    angles = []
    for k in range(len(arms)):
        xs = [r["angle"] for r in rows if r["arm"] == k and r["angle"] is not None]
        walls = [r["wall"] for r in rows if r["arm"] == k]
        angles.append(xs)
        sd = statistics.stdev(xs) if len(xs) > 1 else float("nan")
        mean = statistics.mean(xs) if xs else float("nan")
        print(
            f"arm {k}: {mean:.2f}° ± {sd:.2f}° (n = {len(xs)} of {len(seeds)}), "
            f"wall {sum(walls):.0f} s in all"
        )
    for k in range(1, len(arms)):
        if len(angles[0]) > 1 and len(angles[k]) > 1:
            t, df, p = welch(angles[0], angles[k])
            diff = statistics.mean(angles[k]) - statistics.mean(angles[0])
            print(f"arm {k} - arm 0: {diff:+.2f}°, Welch t = {t:.2f}, {df:.1f} degrees of freedom, p = {p:.2f}")
    print(f"runs in {out}")


if __name__ == "__main__":
    main()
