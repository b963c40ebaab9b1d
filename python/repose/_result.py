"""The result of a run: its summary.json as a dict, its output folder and its pictures."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, List, Optional

from ._repose import summary_number

PICTURE_SUFFIXES = (".png", ".svg")
#: The header line of `states.csv`.
STATES_HEADER = "t,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz"


def _first_line(path: Path) -> str:
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline().rstrip("\n")
    except (OSError, UnicodeDecodeError):
        return ""


class Result:
    """What `repose.run` returns: the run's `summary.json` as a dict (`summary`), the output
    folder (`out_dir`), the pictures an experiment drew (`pictures`), and why the run stopped
    early (`interrupted`: `None`, `"stop_at"` or `"SIGINT"`).

    Every key of the summary is an attribute too: `result.angle_of_repose_deg`,
    `result.simulated_time`, `result.kinetic_energy`, and an experiment's other responses
    (`result.dynamic_angle_of_repose_deg` of a drum, ...).
    """

    def __init__(
        self,
        summary: Dict[str, Any],
        out_dir: Path,
        interrupted: Optional[str] = None,
        instability: Optional[str] = None,
    ) -> None:
        self.summary: Dict[str, Any] = summary
        self.out_dir: Path = Path(out_dir)
        self.interrupted: Optional[str] = interrupted
        self.instability: Optional[str] = instability

    @property
    def status(self) -> str:
        """`"completed"`, `"interrupted"`, or how the run ended (`"unstable: ..."`)."""
        return self.summary["status"]

    @property
    def outputs(self) -> List[Path]:
        """Every file the run wrote, as paths inside `out_dir`."""
        return [self.out_dir / f for f in self.summary.get("outputs", [])]

    @property
    def pictures(self) -> List[Path]:
        """The pictures the run drew (an experiment's profile and plots), PNG and SVG."""
        return [p for p in self.outputs if p.suffix in PICTURE_SUFFIXES]

    @property
    def angle_of_repose_deg(self) -> Optional[float]:
        """The angle of repose by the experiment's primary method [deg], or `None`."""
        return self.summary.get("angle_of_repose_deg")

    def states(self) -> Dict[str, Any]:
        """The run's `states.csv` as numpy arrays, one per column (`t`, `id`, `x`, `y`, `z`,
        `vx`..., `wx`..., `qw`, `qx`, `qy`, `qz`; one row per particle and output time), float64
        but `id`, int64. Raises `FileNotFoundError` when the case wrote no states (`[output]
        states`)."""
        import numpy as np

        for path in self.outputs:
            if path.suffix == ".csv" and _first_line(path) == STATES_HEADER:
                break
        else:
            raise FileNotFoundError(f"the run in {self.out_dir} wrote no states.csv")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        columns = STATES_HEADER.split(",")
        out = {c: table[:, i] for i, c in enumerate(columns)}
        out["id"] = out["id"].astype(np.int64)
        return out

    def response(self, path: str) -> Optional[float]:
        """The number at `path` in the summary, a study's `response` key path (dotted keys, `[i]`
        for array entries: `"experiment.methods.surface_fit.angle_deg"`, `"walls[0].force[2]"`),
        or `None` where the run wrote none."""
        return summary_number(json.dumps(self.summary), path)

    def __getattr__(self, name: str) -> Any:
        summary = self.__dict__.get("summary", {})
        if name in summary:
            return summary[name]
        raise AttributeError(f"the run's summary has no {name!r} (keys: {', '.join(summary)})")

    def __repr__(self) -> str:
        return (
            f"<repose.Result {self.summary.get('case')!r}: {self.status}, "
            f"t = {self.summary.get('simulated_time')} s, in {self.out_dir}>"
        )
