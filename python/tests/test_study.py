"""Studies from Python: the files of `repose sweep`, read back; resuming; bad study files."""

import pytest

import repose
from conftest import ROOT

BALL = ROOT / "crates/repose/tests/cases/study-ball.toml"

SWEEP = f"""[study]
name = "tiny"
base_case = '{BALL}'
response = "kinetic_energy"
repeats = 2
seed = 10
[[study.parameters]]
name = "e_pw"
path = "interactions[steel,glass].restitution"
values = [0.5, 0.9]
"""


def test_a_sweep_gives_the_runs_and_points_of_repose_sweep(cli, tmp_path):
    study = tmp_path / "tiny.toml"
    study.write_text(SWEEP)
    result = repose.sweep(study, out=tmp_path / "py", jobs=2)
    out = cli("sweep", study, "--out", tmp_path / "cli", "--jobs", "2", "-q")
    assert out.returncode == 0, out.stderr
    assert [r["run"] for r in result.runs] == ["p000-r00", "p000-r01", "p001-r00", "p001-r01"]
    assert [r["seed"] for r in result.runs] == [10, 11, 1010, 1011]
    assert all(r["status"] == "ok" for r in result.runs)
    cli_result = repose._study.StudyResult(tmp_path / "cli")
    assert [r["response"] for r in result.runs] == [r["response"] for r in cli_result.runs]
    assert len(result.points) == 2 and result.points[1]["n"] == 2
    assert result.study["runs"]["executed"] == 4
    assert result.report.exists()
    # Again: every run is found finished and none runs again.
    again = repose.sweep(study, out=tmp_path / "py")
    assert again.study["runs"]["executed"] == 0 and again.study["runs"]["reused"] == 4
    assert [r["response"] for r in again.runs] == [r["response"] for r in result.runs]


def test_a_study_that_cannot_run_raises_study_error_with_each_problem(tmp_path):
    study = tmp_path / "bad.toml"
    study.write_text(SWEEP.replace('"kinetic_energy"', '"kinetic_enrgy"').replace(
        "restitution", "restitutoin"))
    with pytest.raises(repose.StudyError) as raised:
        repose.sweep(study, out=tmp_path / "out")
    assert raised.value.problems
    assert str(raised.value) == "\n".join(raised.value.problems)
    with pytest.raises(ValueError, match="jobs must be at least 1"):
        repose.sweep(study, jobs=0)


def test_tables_are_dataframes_when_pandas_is_installed(tmp_path):
    pandas = pytest.importorskip("pandas")
    study = tmp_path / "tiny.toml"
    study.write_text(SWEEP)
    frame = repose.sweep(study, out=tmp_path / "out").frame("runs")
    assert isinstance(frame, pandas.DataFrame) and len(frame) == 4
