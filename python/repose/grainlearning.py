"""GrainLearning (https://grainlearning.readthedocs.io) on repose: a callback for its Bayesian
calibration that runs each parameter sample as a repose case, in this process.

    import repose, repose.grainlearning
    from grainlearning import BayesianCalibration

    case = repose.Case.from_file("cases/calibration/ball-drop.toml")
    run_sim = repose.grainlearning.callback(
        case,
        parameters={"e": "interactions[glass,steel].restitution"},
        responses=["measurements.apex"],
        out="gl-runs",
    )
    calibration = BayesianCalibration.from_dict({..., "callback": run_sim, ...})
    calibration.run()

GrainLearning stops an iteration when it gets fewer results than samples, so a sample whose run
fails (a case that cannot run with its values, an unstable run, a response the run did not
give) is given `failed_value` for every response: a value so far from any measurement that the
likelihood gives the sample no weight. The runs that failed are listed in `failures`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from . import Case, CaseError, UnstableRunError, run

#: What a failed sample gives for each response: far enough from any measurement for the
#: likelihood to give it no weight, and finite (NaN would spoil every sample's weight).
FAILED_VALUE = 1.0e20


CaseLike = Union[Case, str, "os.PathLike[str]"]


def _case(c: CaseLike) -> Case:
    return c if isinstance(c, Case) else Case.from_file(os.fspath(c))


class Callback:
    """A GrainLearning callback: `callback(calib)` runs each row of `calib.system.param_data`
    and hands the responses to `calib.system.set_sim_data`. Make one with `callback(...)`."""

    def __init__(
        self,
        cases: Dict[str, Case],
        parameters: Mapping[str, Union[str, Sequence[str]]],
        responses: Sequence[Tuple[str, str]],
        out: Union[str, "os.PathLike[str]"],
        threads: Optional[int],
        failed_value: float,
    ) -> None:
        self.cases = cases
        self.parameters: Dict[str, List[str]] = {
            name: [paths] if isinstance(paths, str) else list(paths)
            for name, paths in parameters.items()
        }
        #: `(case label, key path)` of each response, in GrainLearning's `obs_names` order.
        self.responses: List[Tuple[str, str]] = list(responses)
        self.out = Path(out)
        self.threads = threads
        self.failed_value = float(failed_value)
        #: `(iteration, sample, values, why)` of every sample whose run failed.
        self.failures: List[Tuple[int, int, Dict[str, float], str]] = []

    def run_sample(self, values: Dict[str, float], out_dir: Path) -> List[float]:
        """Runs each case with `values` (parameter name: value in SI units) into `out_dir` (into
        `out_dir/<label>` when there are several cases) and returns the responses, in the order
        of `responses`.

        Raises `CaseError`, `UnstableRunError` or `KeyError` (a response the run did not give).
        """
        changes = {path: value for name, value in values.items() for path in self.parameters[name]}
        results = {}
        for label, base in self.cases.items():
            case = base.copy()
            case.update(changes)
            where = out_dir if len(self.cases) == 1 else out_dir / label
            results[label] = run(case, out=where, threads=self.threads)
        found = []
        for label, path in self.responses:
            v = results[label].response(path)
            if v is None:
                raise KeyError(
                    f"the run gave no number at {path!r} (status: {results[label].status})"
                )
            found.append(v)
        return found

    def __call__(self, calib: Any, **_kwargs: Any) -> None:
        import numpy as np

        # GrainLearning 2.0 hands the calibration (`calib.system`); its 1.x the system itself.
        system = getattr(calib, "system", calib)
        names = list(getattr(system, "param_names", None) or self.parameters)
        unknown = [n for n in names if n not in self.parameters]
        if unknown:
            raise ValueError(
                f"GrainLearning's parameters {unknown} have no key path in `parameters` "
                f"(it has {list(self.parameters)})"
            )
        iteration = int(getattr(calib, "curr_iter", 0))
        data = []
        for i, row in enumerate(np.asarray(system.param_data, dtype=float)):
            values = {name: float(v) for name, v in zip(names, row)}
            out_dir = self.out / f"iter{iteration}" / f"sample{i:04d}"
            try:
                found = self.run_sample(values, out_dir)
            except (CaseError, UnstableRunError, KeyError, OSError) as e:
                self.failures.append((iteration, i, values, str(e)))
                found = [self.failed_value] * len(self.responses)
            # One row per response, one column per control step (a run gives one value).
            data.append(np.array(found, dtype=float).reshape(len(self.responses), 1))
        system.set_sim_data(data)


def callback(
    base_case: Union[CaseLike, Mapping[str, CaseLike]],
    parameters: Mapping[str, Union[str, Sequence[str]]],
    responses: Sequence[Union[str, Tuple[str, str]]],
    out: Union[str, "os.PathLike[str]"] = "grainlearning-runs",
    threads: Optional[int] = None,
    failed_value: float = FAILED_VALUE,
) -> Callback:
    """A callback for GrainLearning's `BayesianCalibration` (`"callback": ...`).

    - `base_case`: the case (or case file) every sample starts from; or, for several tests at
      once, a dict of them by a label (`{"drop": ..., "roll": ...}`), each run once per sample.
    - `parameters`: GrainLearning's parameter name → the study key path (or key paths) it sets
      in every case, in SI units: `{"mu": "interactions[glass,glass].sliding_friction"}`.
    - `responses`: key paths into each run's `summary.json` (as a study's `response`), one per
      observable of GrainLearning's `obs_names`, in that order; with several cases, each a
      `(label, key path)` pair.
    - `out`: runs go into `out/iter<k>/sample<i>/` (and `.../<label>/` with several cases).
    - `failed_value`: what a failed run gives for each response (see the module's help).
    """
    if isinstance(base_case, Mapping):
        cases = {str(label): _case(c) for label, c in base_case.items()}
    else:
        cases = {"case": _case(base_case)}
    pairs: List[Tuple[str, str]] = []
    for r in responses:
        if isinstance(r, str):
            if len(cases) != 1:
                raise ValueError(
                    f"with several cases each response is a (label, key path) pair, not {r!r}"
                )
            pairs.append((next(iter(cases)), r))
        else:
            label, path = r
            if label not in cases:
                raise ValueError(f"response {r!r}: no case labelled {label!r} ({list(cases)})")
            pairs.append((label, path))
    return Callback(cases, parameters, pairs, out, threads, failed_value)


__all__ = ["Callback", "FAILED_VALUE", "callback"]
