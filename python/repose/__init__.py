"""repose, a discrete element method simulator, from Python.

- `Case.from_file(path)` / `Case.from_toml(text)`: a case read and checked as `repose check`
  reads it; `case.set(key_path, value)` changes a value at a study key path; `case.check()`
  gives the numbers `repose check` prints.
- `run(case, out=...)`: runs it as `repose run` does (same outputs, same bits) and returns a
  `Result` with the summary as a dict.
- `case.build()`: a `Simulation` to step (`step(n)`, `run_until(t)`) and read as numpy arrays.
- `sweep(study)` and `calibrate(study)`: the studies of `repose sweep` and `repose calibrate`.
- `repose.grainlearning.callback(...)`: a callback for GrainLearning's Bayesian calibration.

Long calls release the GIL, so runs in several threads use several cores; Ctrl-C stops a run
with a checkpoint (resume it with `run(case, out=..., resume=True)`) and raises
`KeyboardInterrupt`.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Optional, Union

from ._repose import (
    Case,
    CaseError,
    Problem,
    ResumeError,
    Simulation,
    StudyError,
    UnstableRunError,
    __version__,
    cores,
)
from ._repose import run_case as _run_case
from ._result import Result
from ._study import calibrate, sweep

__all__ = [
    "Case",
    "CaseError",
    "Problem",
    "ResumeError",
    "Result",
    "ReposeWarning",
    "Simulation",
    "StudyError",
    "UnstableRunError",
    "__version__",
    "calibrate",
    "cores",
    "run",
    "sweep",
]


class ReposeWarning(UserWarning):
    """A case's warning: something that runs, but probably not as meant (`repose run` prints
    them as `warning: ...`)."""


def run(
    case: Union[Case, str, "os.PathLike[str]"],
    out: Union[str, "os.PathLike[str]", None] = None,
    threads: Optional[int] = None,
    progress: bool = False,
    resume: bool = False,
    stop_at: Optional[float] = None,
    export_geometry: bool = False,
    allow_other_build: bool = False,
) -> Result:
    """Runs `case` (a `Case`, or the path of a case file) as `repose run` does, writing the same
    files (`summary.json`, `states.csv`, ...) with the same bits, and returns its `Result`: the
    summary as a dict, the output folder and the pictures.

    - `out`: the output folder (default: beside the case file, `<name>.out`, as `repose run`).
    - `threads`: worker threads (default: all cores); the results are the same for any count.
    - `progress`: draw `repose run`'s progress bar on stderr when it is a terminal.
    - `resume`: continue from the newest checkpoint in `out` (`--resume`).
    - `stop_at`: stop with a checkpoint once the simulated time reaches this [s] (`--stop-at`).
    - `export_geometry`, `allow_other_build`: as `--export-geometry`, `--allow-other-build`.

    The GIL is released while the case runs. Ctrl-C stops the run before its next step with a
    checkpoint and raises `KeyboardInterrupt`, as `repose run` answers SIGINT.

    Raises `CaseError` (a case file that cannot run), `ResumeError`, `UnstableRunError` (its
    `result` holds what was written up to then), `OSError` for I/O errors.
    """
    if not isinstance(case, Case):
        case = Case.from_file(os.fspath(case))
    for w in case.warnings:
        warnings.warn(w, ReposeWarning, stacklevel=2)
    raw = _run_case(
        case,
        out=None if out is None else os.fspath(out),
        threads=threads,
        progress=progress,
        resume=resume,
        stop_at=stop_at,
        export_geometry=export_geometry,
        allow_other_build=allow_other_build,
    )
    result = Result(
        summary=raw["summary"],
        out_dir=Path(raw["out_dir"]),
        interrupted=raw["interrupted"],
        instability=raw["instability"],
    )
    if result.instability is not None:
        err = UnstableRunError(
            f"{result.instability}; what was written up to then is in {result.out_dir}"
        )
        err.result = result
        raise err
    return result
