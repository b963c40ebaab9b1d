"""Shared fixtures: the repository, the tests' tiny case, and the `repose` command line the
Python package is compared with (`REPOSE_BIN`, else the workspace's debug or release build)."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASES = Path(__file__).resolve().parent / "cases"


def _cli() -> Path:
    given = os.environ.get("REPOSE_BIN")
    if given:
        return Path(given)
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "repose"
        if p.exists():
            return p
    pytest.fail(
        "no repose binary to compare with: build it (cargo build -p repose) or set REPOSE_BIN"
    )


@pytest.fixture(scope="session")
def cli():
    """Runs the `repose` command line; returns the CompletedProcess (text)."""
    binary = _cli()

    def run(*args, cwd=None):
        return subprocess.run(
            [str(binary), *map(str, args)], capture_output=True, text=True, cwd=cwd
        )

    return run


@pytest.fixture
def balls(tmp_path):
    """The tiny case, copied into a fresh folder (its outputs go beside it)."""
    p = tmp_path / "balls.toml"
    shutil.copy(CASES / "balls.toml", p)
    return p


def without_timing(summary: dict) -> dict:
    """A summary without what depends on the machine's speed."""
    return {
        k: v
        for k, v in summary.items()
        if k not in ("wall_time", "sphere_steps_per_second", "stage_times")
    }
