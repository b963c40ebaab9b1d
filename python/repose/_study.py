"""Studies: `sweep` and `calibrate` run a study file as `repose sweep` and `repose calibrate` do,
into the same folder, and read back what they wrote."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

from ._repose import run_study as _run_study

PathLike = Union[str, "os.PathLike[str]"]


def _value(text: str) -> Any:
    """A CSV field as a number where it reads as one, `None` where it is empty."""
    if text == "":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if text in ("true", "false"):
        return text == "true"
    return text


def _read_csv(path: Path) -> List[Dict[str, Any]]:
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: _value(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _read_json(path: Path) -> Optional[Dict[str, Any]]:
    if not path.exists():
        return None
    with open(path, encoding="utf-8") as f:
        return json.load(f)


class StudyResult:
    """What a study wrote into `out_dir`, read back: `runs` (the rows of runs.csv), `points`
    (points.csv of a sweep, design.csv of a calibration), `validation` (validation.csv),
    `study` (study.json), `estimate` (estimate.json) and `posterior` (posterior.json of a Bayesian
    calibration), each `None` or empty where the study wrote none. `frame(name)` gives a table as
    a pandas DataFrame when pandas is installed.
    """

    def __init__(self, out_dir: Path) -> None:
        self.out_dir: Path = Path(out_dir)
        self.runs: List[Dict[str, Any]] = _read_csv(self.out_dir / "runs.csv")
        points = self.out_dir / "points.csv"
        if not points.exists():
            points = self.out_dir / "design.csv"
        self.points: List[Dict[str, Any]] = _read_csv(points)
        self.validation: List[Dict[str, Any]] = _read_csv(self.out_dir / "validation.csv")
        self.study: Optional[Dict[str, Any]] = _read_json(self.out_dir / "study.json")
        self.estimate: Optional[Dict[str, Any]] = _read_json(self.out_dir / "estimate.json")
        self.posterior: Optional[Dict[str, Any]] = _read_json(self.out_dir / "posterior.json")

    @property
    def report(self) -> Path:
        """The study's HTML report."""
        return self.out_dir / "report.html"

    def frame(self, name: str = "points") -> Any:
        """The table `name` (`"runs"`, `"points"` or `"validation"`) as a pandas DataFrame.

        Raises `ImportError` when pandas is not installed (it is never required).
        """
        import pandas  # noqa: PLC0415 (optional dependency)

        rows = {"runs": self.runs, "points": self.points, "validation": self.validation}[name]
        return pandas.DataFrame(rows)

    def __repr__(self) -> str:
        return f"<repose.StudyResult {len(self.runs)} run(s) in {self.out_dir}>"


def sweep(
    study: PathLike,
    out: Optional[PathLike] = None,
    jobs: Optional[int] = None,
    progress: bool = False,
) -> StudyResult:
    """Runs the study file `study` as `repose sweep` does, into `out` (default: beside the study
    file, `<name>.study/`), `jobs` runs at once (default: the study file's `jobs`, else all
    cores), and returns what it wrote. Runs found finished in `out` are not run again, so the
    same call resumes an interrupted sweep.

    Raises `StudyError` (every problem of the study file, its base case or a patched case) and
    `KeyboardInterrupt` on Ctrl-C, after the runs in flight wrote their checkpoints.
    """
    out_dir = _run_study(
        os.fspath(study),
        "sweep",
        out=None if out is None else os.fspath(out),
        jobs=jobs,
        progress=progress,
    )
    return StudyResult(Path(out_dir))


def calibrate(
    study: PathLike,
    out: Optional[PathLike] = None,
    jobs: Optional[int] = None,
    progress: bool = False,
) -> StudyResult:
    """Runs the calibration file `study` as `repose calibrate` does (a grid calibration or a
    Bayesian one, `[bayes]`), into `out` (default: beside the file, `<name>.calibration/`), and
    returns what it wrote: `estimate` of a grid calibration, `posterior` of a Bayesian one.
    Resumable as `sweep`.
    """
    out_dir = _run_study(
        os.fspath(study),
        "calibrate",
        out=None if out is None else os.fspath(out),
        jobs=jobs,
        progress=progress,
    )
    return StudyResult(Path(out_dir))
