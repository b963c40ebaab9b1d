"""Types of the native part of the `repose` package (re-exported by `repose`)."""

import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Value = Union[bool, int, float, str, List[Any], Dict[str, Any]]

__version__: str

class CaseError(ValueError):
    """A case that cannot run; `problems` lists every problem found."""

    problems: List[Problem]

class StudyError(ValueError):
    """A study (or a case it patches) that cannot run; `problems` lists each line."""

    problems: List[str]

class ResumeError(ValueError):
    """A resume that cannot go ahead."""

class UnstableRunError(RuntimeError):
    """A run that went unstable; `result` holds what it wrote (set by `repose.run`)."""

    result: Any

class Problem:
    """One problem of a case, as `repose check` reports it."""

    @property
    def file(self) -> str: ...
    @property
    def line(self) -> Optional[int]: ...
    @property
    def column(self) -> Optional[int]: ...
    @property
    def key(self) -> str: ...
    @property
    def message(self) -> str: ...
    @property
    def hint(self) -> Optional[str]: ...
    @property
    def kind(self) -> str: ...
    @property
    def text(self) -> str:
        """The problem as one line, as the command line prints it (also `str(problem)`)."""

class Case:
    """A case ready to run, read and checked as `repose check` reads it."""

    @classmethod
    def from_file(cls, path: _Path, base_dir: Optional[_Path] = None) -> Case: ...
    @classmethod
    def from_toml(
        cls, text: str, base_dir: Optional[_Path] = None, name: str = "case"
    ) -> Case: ...
    def set(self, key_path: str, value: _Value) -> None: ...
    def update(self, values: Mapping[str, _Value]) -> None: ...
    def check(self) -> Dict[str, Any]: ...
    def build(self, threads: Optional[int] = None) -> Simulation: ...
    def resume(
        self, path: _Path, threads: Optional[int] = None, allow_other_build: bool = False
    ) -> Simulation: ...
    def copy(self) -> Case: ...
    def __copy__(self) -> Case: ...
    def __deepcopy__(self, memo: Any) -> Case: ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> Optional[Path]: ...
    @property
    def base_dir(self) -> Path: ...
    @property
    def duration(self) -> float: ...
    @property
    def time_step(self) -> float: ...
    @property
    def seed(self) -> int: ...
    @property
    def experiment(self) -> Optional[str]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def toml(self) -> str: ...
    @property
    def resolved_toml(self) -> str: ...

class Simulation:
    """A case's world stepped by the engine alone; each state read is a fresh numpy array."""

    def step(self, n: int = 1) -> None: ...
    def run_until(self, t: float) -> None: ...
    @property
    def time(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def time_step(self) -> float: ...
    @property
    def name(self) -> str: ...
    @property
    def particles(self) -> int: ...
    @property
    def spheres(self) -> int: ...
    @property
    def wall_names(self) -> List[str]: ...
    def positions(self) -> npt.NDArray[np.float64]:
        """(particles, 3) [m]"""
    def velocities(self) -> npt.NDArray[np.float64]:
        """(particles, 3) [m/s]"""
    def angular_velocities(self) -> npt.NDArray[np.float64]:
        """(particles, 3) [rad/s]"""
    def orientations(self) -> npt.NDArray[np.float64]:
        """(particles, 4), (w, x, y, z)"""
    def forces(self) -> npt.NDArray[np.float64]:
        """(particles, 3) [N]"""
    def torques(self) -> npt.NDArray[np.float64]:
        """(particles, 3) [N m]"""
    def masses(self) -> npt.NDArray[np.float64]:
        """(particles,) [kg]"""
    def body_ids(self) -> npt.NDArray[np.uint32]:
        """(particles,)"""
    def sphere_positions(self) -> npt.NDArray[np.float64]:
        """(spheres, 3) [m]"""
    def radii(self) -> npt.NDArray[np.float64]:
        """(spheres,) [m]"""
    def sphere_bodies(self) -> npt.NDArray[np.uint32]:
        """(spheres,)"""
    def contact_pairs(self) -> npt.NDArray[np.uint32]:
        """(contacts, 2)"""
    def wall_forces(self) -> npt.NDArray[np.float64]:
        """(walls, 3) [N]"""
    def kinetic_energy(self) -> float: ...
    def checkpoint(self, out: _Path) -> Path: ...

def run_case(
    case: Case,
    out: Optional[_Path] = None,
    threads: Optional[int] = None,
    progress: bool = False,
    resume: bool = False,
    stop_at: Optional[float] = None,
    export_geometry: bool = False,
    allow_other_build: bool = False,
) -> Dict[str, Any]: ...
def run_study(
    path: _Path,
    mode: str,
    out: Optional[_Path] = None,
    jobs: Optional[int] = None,
    progress: bool = False,
) -> Path: ...
def summary_number(summary: str, path: str) -> Optional[float]: ...
def cores() -> int: ...
