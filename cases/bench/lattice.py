#!/usr/bin/env python3
"""The scaling benchmark (docs/performance.md, "Cost against the number of spheres").

A simple cubic lattice of touching 6 mm spheres, 25 layers on a floor, the dense column's
material (cases/bench/column-10k.toml), dt = 1e-5 s, 1000 steps, one thread: the same work per
sphere at every size, so sphere-steps per second should not depend on the size.

    cases/bench/lattice.py OUT_DIR SIZE [SIZE ...]     # writes OUT_DIR/lattice-SIZE.{toml,csv}
    cases/bench/lattice.py --run OUT_DIR 10000 160000  # ... and runs each with target/release/repose
    REPOSE=/other/build/repose cases/bench/lattice.py --run OUT_DIR 10000   # another build
    cases/bench/lattice.py --run --rounds 5 OUT_DIR 10000 160000  # sizes in turn, 5 rounds, and
                                                   # each size's throughput against the first's
    cases/bench/lattice.py --run --steps 200 OUT_DIR 10000 40000 160000 640000  # fewer steps

Each run prints its cost per sphere-step, its peak resident memory per sphere (the process's
whole peak over the spheres: the fixed part shows at the small sizes) and the host's last-level
cache: the cost per sphere rises where the spheres' working set outgrows that cache, a property of
the host, not a target.

SIZE is rounded up to a square of columns times 25 layers (10000 = 20 x 20 x 25; 160000 = 80 x 80
x 25; 500000 -> 142 x 142 x 25 = 504100). The spheres are in the memory order of a row-by-row scan
(x fastest, then y, then z), as a generator writes them; the engine's spatial sort reorders them.
"""

import json
import math
import os
import statistics
import subprocess
import sys

LAYERS = 25
DIAMETER = 6e-3  # m, touching: the centres are one diameter apart
STEPS = 1000
TIME_STEP = 1e-5  # s

CASE = """# Scaling benchmark: a {nx} x {nx} x {layers} simple cubic lattice of touching 6 mm spheres
# ({n} spheres) on a floor, written by cases/bench/lattice.py; the column's material.
[simulation]
duration = {duration}
time_step = {dt}
gravity = [0.0, 0.0, -9.81]
skin = "0.3 mm"

[contact]
normal = "hertz"
tangential = "mindlin-no-slip"
rolling = "constant-torque"

[materials.pellet]
density = 1227.0
youngs_modulus = "73.33 MPa"
poisson_ratio = 0.3

[materials.wall]
density = 1227.0
youngs_modulus = "73.33 MPa"
poisson_ratio = 0.3

[[interactions]]
materials = ["pellet", "pellet"]
restitution = 0.62
sliding_friction = 0.49
rolling_friction = 0.02

[[interactions]]
materials = ["pellet", "wall"]
restitution = 0.5
sliding_friction = 0.2
rolling_friction = 0.02

[[interactions]]
materials = ["wall", "wall"]
restitution = 0.5
sliding_friction = 0.2
rolling_friction = 0.02

[[particle_files]]
file = "lattice-{n}.csv"
material = "pellet"

[[walls]]
name = "floor"
material = "wall"
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }}
"""


def columns(size):
    """Columns per side: the smallest square of columns that holds size spheres in LAYERS."""
    return max(1, math.ceil(math.sqrt(size / LAYERS) - 1e-9))


def write(out, size, steps=STEPS):
    nx = columns(size)
    n = nx * nx * LAYERS
    r = DIAMETER / 2
    half = (nx - 1) * DIAMETER / 2  # centred on the axis
    with open(os.path.join(out, f"lattice-{n}.csv"), "w") as f:
        f.write("x,y,z,vx,vy,vz,wx,wy,wz,radius\n")
        for k in range(LAYERS):
            z = r + k * DIAMETER
            for j in range(nx):
                y = j * DIAMETER - half
                for i in range(nx):
                    x = i * DIAMETER - half
                    f.write(f"{x:.9e},{y:.9e},{z:.9e},0,0,0,0,0,0,{r:.6e}\n")
    case = os.path.join(out, f"lattice-{n}.toml")
    with open(case, "w") as f:
        f.write(
            CASE.format(
                nx=nx,
                layers=LAYERS,
                n=n,
                duration=repr(steps * TIME_STEP),
                dt=repr(TIME_STEP),
            )
        )
    return n, case


def last_level_cache():
    """The size of this host's last-level cache as Linux says it (e.g. "32768K"), or "unknown"."""
    base = "/sys/devices/system/cpu/cpu0/cache"
    best = (0, "unknown")
    for index in sorted(os.listdir(base)) if os.path.isdir(base) else []:
        try:
            with open(os.path.join(base, index, "level")) as f:
                level = int(f.read())
            with open(os.path.join(base, index, "size")) as f:
                size = f.read().strip()
        except (OSError, ValueError):
            continue
        if level > best[0]:
            best = (level, f"L{level} {size}")
    return best[1]


def main(argv):
    run = argv[:1] == ["--run"]
    if run:
        argv = argv[1:]
    rounds = 1
    if run and argv[:1] == ["--rounds"]:
        if len(argv) < 2 or not argv[1].isdigit() or int(argv[1]) < 1:
            sys.exit("lattice.py: --rounds takes a whole number of rounds, at least 1")
        rounds, argv = int(argv[1]), argv[2:]
    steps = STEPS
    if argv[:1] == ["--steps"]:
        if len(argv) < 2 or not argv[1].isdigit() or int(argv[1]) < 1:
            sys.exit("lattice.py: --steps takes a whole number of steps, at least 1")
        steps, argv = int(argv[1]), argv[2:]
    if len(argv) < 2:
        sys.exit(__doc__)
    out = argv[0]
    os.makedirs(out, exist_ok=True)
    repose = os.environ.get("REPOSE") or os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "../../target/release/repose")
    cases = [write(out, size, steps) for size in map(int, argv[1:])]
    if not run:
        for _, case in cases:
            print(case)
        return
    print(f"host: last-level cache {last_level_cache()}; {steps} steps a run, one thread", flush=True)
    rates = {n: [] for n, _ in cases}
    for r in range(rounds):
        for n, case in cases:
            child = subprocess.Popen([repose, "run", case, "--threads", "1"],
                                     stdout=subprocess.DEVNULL)
            _, status, usage = os.wait4(child.pid, 0)
            if os.waitstatus_to_exitcode(status) != 0:
                sys.exit(f"lattice.py: {repose} run {case} failed")
            peak = usage.ru_maxrss * 1024  # bytes (Linux gives KiB)
            with open(os.path.join(out, f"lattice-{n}.out", "summary.json")) as f:
                s = json.load(f)
            rates[n].append(s["sphere_steps_per_second"] / 1e6)
            stages = ", ".join(f"{k} {v:.2f}" for k, v in s["stage_times"].items())
            prefix = f"round {r + 1}: " if rounds > 1 else ""
            print(f"{prefix}{n} spheres: {rates[n][-1]:.2f} M sphere-steps/s "
                  f"({1e3 / rates[n][-1]:.0f} ns a sphere-step), wall {s['wall_time']:.1f} s, "
                  f"peak memory {peak / 2**20:.0f} MiB ({peak / n:.0f} B a sphere); {stages}",
                  flush=True)
    if rounds > 1:
        # Each size against the first size of the same round: runs minutes apart on a shared
        # host differ by more than the sizes do, neighbours in time much less.
        first = cases[0][0]
        print(f"\nthroughput against {first} spheres, each round's runs side by side:")
        for n, _ in cases[1:]:
            ratios = sorted(a / b for a, b in zip(rates[n], rates[first]))
            median = statistics.median(ratios)
            print(f"{n} spheres: median {100 * (median - 1):+.1f} % "
                  f"(rounds {', '.join(f'{100 * (x - 1):+.1f}' for x in ratios)} %)")


if __name__ == "__main__":
    main(sys.argv[1:])
