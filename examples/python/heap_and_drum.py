"""A heap's profile and a rotating drum's free surface, from the final state of two runs read as
numpy arrays, plotted with matplotlib.

    pip install ./python matplotlib
    python examples/python/heap_and_drum.py        # from the repository's root; writes two PNGs

The heap is cases/tests/lifting-cylinder.toml (600 pellets lifted out of a cylinder: minutes on
two cores), the drum cases/examples/rotating-drum-glass.toml. Not run by CI (matplotlib is not
installed there).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import repose  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def final_state(case_file: Path, out: str) -> dict:
    """Runs the case with states written at its end only, and returns that last state."""
    case = repose.Case.from_file(case_file)
    case.set("output.states", {"every": case.duration, "file": "states.csv"})
    result = repose.run(case, out=out)
    print(result)
    states = result.states()
    last = states["t"] == states["t"].max()
    return {k: v[last] for k, v in states.items()}


def heap_profile() -> None:
    s = final_state(ROOT / "cases/tests/lifting-cylinder.toml", "heap.out")
    r = np.hypot(s["x"], s["y"])
    edges = np.linspace(0.0, r.max(), 25)
    which = np.digitize(r, edges)
    centres, tops = [], []
    for i in range(1, len(edges)):
        z = s["z"][which == i]
        if len(z):
            centres.append(0.5 * (edges[i - 1] + edges[i]))
            tops.append(z.max())
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.scatter(r * 1e3, s["z"] * 1e3, s=2, alpha=0.3, label="particle centres")
    ax.plot(np.array(centres) * 1e3, np.array(tops) * 1e3, "k-", label="profile (highest per ring)")
    ax.set_xlabel("distance from the axis [mm]")
    ax.set_ylabel("height [mm]")
    ax.legend()
    fig.savefig("heap-profile.png", dpi=150, bbox_inches="tight")


def drum_surface() -> None:
    s = final_state(ROOT / "cases/examples/rotating-drum-glass.toml", "drum.out")
    # Seen along the drum's axis (y): the highest particle in each slice across the drum.
    edges = np.linspace(s["x"].min(), s["x"].max(), 30)
    which = np.digitize(s["x"], edges)
    xs = [0.5 * (edges[i - 1] + edges[i]) for i in range(1, len(edges)) if np.any(which == i)]
    zs = [s["z"][which == i].max() for i in range(1, len(edges)) if np.any(which == i)]
    slope, _ = np.polyfit(xs[3:-3], zs[3:-3], 1)
    fig, ax = plt.subplots(figsize=(4, 4))
    ax.scatter(s["x"] * 1e3, s["z"] * 1e3, s=2, alpha=0.3)
    ax.plot(np.array(xs) * 1e3, np.array(zs) * 1e3, "k-")
    ax.set_aspect("equal")
    ax.set_title(f"free surface: {np.degrees(np.arctan(abs(slope))):.1f}° from the horizontal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    fig.savefig("drum-surface.png", dpi=150, bbox_inches="tight")


if __name__ == "__main__":
    heap_profile()
    drum_surface()
