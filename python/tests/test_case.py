"""Cases from Python: reading, checking, setting values at key paths, and CaseError."""

import copy
import re
from pathlib import Path

import pytest

import repose
from conftest import CASES, ROOT

BAD = sorted((ROOT / "crates/repose-case/tests/fixtures/bad").glob("*.toml"))


def test_the_version_is_the_command_line_s(cli):
    out = cli("--version")
    assert out.returncode == 0
    assert out.stdout.strip() == f"repose {repose.__version__}"


def test_check_gives_the_numbers_and_the_report_of_repose_check(cli, balls):
    case = repose.Case.from_file(balls)
    facts = case.check()
    out = cli("check", balls)
    assert out.returncode == 0, out.stderr
    # The memory available changes from one moment to the next.
    avail = re.compile(r"[0-9.]+ MB avail")
    assert avail.sub("", out.stdout) == avail.sub("", facts["report"] + f"ok: {balls} can run\n")
    assert facts["particles"] == 3 and facts["spheres"] == 3 and facts["walls"] == 1
    assert facts["time_step"] == case.time_step
    assert facts["steps"] > 0 and facts["memory_bytes"] > 0
    assert f"{facts['steps']} steps" in facts["report"]


def test_from_toml_reads_relative_files_from_base_dir(tmp_path):
    text = (CASES / "balls.toml").read_text()
    case = repose.Case.from_toml(text, base_dir=tmp_path, name="inline")
    assert case.name == "inline" and case.path is None
    assert case.base_dir == tmp_path
    assert case.check()["particles"] == 3


def test_a_case_given_as_text_names_its_problems_with_line_and_column():
    text = (CASES / "balls.toml").read_text().replace("seed = 1", "seed = 1\nsed = 2")
    with pytest.raises(repose.CaseError) as raised:
        repose.Case.from_toml(text, name="inline")
    (p,) = raised.value.problems
    assert (p.file, p.line, p.column, p.key, p.kind) == ("inline", 9, 1, "simulation.sed", "UnknownKey")
    assert "did you mean `seed`?" in p.message and "duration" in p.hint
    assert str(raised.value) == f"inline:9:1: simulation.sed: {p.message}; hint: {p.hint}"


@pytest.mark.parametrize("fixture", BAD, ids=lambda p: p.name)
def test_every_bad_fixture_raises_case_error_with_the_cli_s_words(cli, fixture):
    """Each bad-input fixture of the case crate: CaseError, whose text is what `repose check`
    prints after its first line, and whose problems carry the parts of each line."""
    with pytest.raises(repose.CaseError) as raised:
        repose.Case.from_file(fixture)
    out = cli("check", fixture)
    assert out.returncode == 2
    assert out.stderr == f"error: {fixture} cannot run:\n{raised.value}\n"
    problems = raised.value.problems
    assert problems and len(problems) == str(raised.value).count("\n") + 1
    for p, line in zip(problems, str(raised.value).split("\n")):
        assert str(p) == line
        assert p.message in line
        if p.key:
            assert p.key in line or "…" in line
        if p.hint:
            assert line.endswith(p.hint) or "…" in line
        if p.line is not None:
            assert f":{p.line}:" in line


def test_set_changes_a_value_at_a_study_key_path(balls):
    case = repose.Case.from_file(balls)
    case.set("interactions[steel,glass].restitution", 0.7)
    assert "restitution = 0.7" in case.toml
    case.set("simulation.duration", "30 ms")
    assert case.duration == pytest.approx(0.03)
    case.update({"particles[0].velocity": [0.0, 0.0, -1.0], "simulation.seed": 7})
    assert case.seed == 7


def test_a_set_that_cannot_run_raises_and_leaves_the_case_unchanged(balls):
    case = repose.Case.from_file(balls)
    before = case.toml
    with pytest.raises(repose.CaseError) as raised:
        case.set("interactions[glass,steel].restitution", 1.5)
    assert raised.value.problems[0].key == "interactions[1].restitution"
    assert case.toml == before
    with pytest.raises(repose.CaseError, match="no entry with materials"):
        case.set("interactions[glass,rubber].restitution", 0.5)
    with pytest.raises(repose.CaseError, match="is not a key"):
        case.set("materials..glass", 1)
    with pytest.raises(TypeError):
        case.set("simulation.seed", object())
    assert case.toml == before


def test_copies_are_independent(balls):
    case = repose.Case.from_file(balls)
    other = copy.copy(case)
    other.set("simulation.seed", 99)
    assert case.seed == 1 and other.seed == 99
    assert copy.deepcopy(case).seed == 1


def test_help_shows_the_docstrings():
    assert "study key path" in repose.Case.set.__doc__
    assert "float64" in repose.Simulation.positions.__doc__
    assert "summary.json" in repose.run.__doc__
    assert Path(repose.__file__).with_name("py.typed").exists()
    assert Path(repose.__file__).with_name("_repose.pyi").exists()


def test_the_stub_names_what_the_module_has():
    """_repose.pyi names every public class, function and method of the extension, and nothing
    it lacks."""
    import ast

    from repose import _repose

    stub = ast.parse(Path(_repose.__file__).with_name("_repose.pyi").read_text())
    top = {n.name for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    top |= {n.target.id for n in stub.body if isinstance(n, ast.AnnAssign)}
    public = {n for n in dir(_repose) if not n.startswith("_")} | {"__version__"}
    assert top == public
    for cls in stub.body:
        if isinstance(cls, ast.ClassDef) and cls.name in ("Case", "Simulation", "Problem"):
            stubbed = {n.name for n in cls.body if isinstance(n, ast.FunctionDef)}
            real = {n for n in dir(getattr(_repose, cls.name)) if not n.startswith("_")}
            assert stubbed - {"__copy__", "__deepcopy__"} == real, cls.name
