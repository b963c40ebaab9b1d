"""Runs from Python: the command line's files and bits, stepping, Ctrl-C, the GIL, errors."""

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import repose
from conftest import without_timing


def test_a_run_writes_the_summary_and_states_of_the_cli_run_byte_for_byte(cli, balls, tmp_path):
    out = cli("run", balls, "--out", tmp_path / "cli", "--threads", "2", "--quiet")
    assert out.returncode == 0, out.stderr
    result = repose.run(repose.Case.from_file(balls), out=tmp_path / "py", threads=2)
    cli_summary = json.loads((tmp_path / "cli/summary.json").read_text())
    py_summary = json.loads((tmp_path / "py/summary.json").read_text())
    assert without_timing(py_summary) == without_timing(cli_summary)
    assert result.summary == py_summary
    assert (tmp_path / "py/states.csv").read_bytes() == (tmp_path / "cli/states.csv").read_bytes()
    assert (tmp_path / "py/case.resolved.toml").read_bytes() == (
        tmp_path / "cli/case.resolved.toml"
    ).read_bytes()
    assert result.status == "completed" and result.interrupted is None
    assert result.out_dir == tmp_path / "py"
    assert result.simulated_time == py_summary["simulated_time"]
    assert result.response("walls[0].force[2]") == py_summary["walls"][0]["force"][2]
    assert result.response("no.such.key") is None
    with pytest.raises(AttributeError):
        result.no_such_key


def test_the_default_output_folder_is_the_cli_s(balls):
    result = repose.run(balls, threads=1)
    assert result.out_dir == balls.with_name("balls.out")


def test_stepping_in_chunks_gives_the_bits_of_one_run(balls, tmp_path):
    case = repose.Case.from_file(balls)
    result = repose.run(case, out=tmp_path / "run", threads=2)
    whole = case.build(threads=1)
    whole.run_until(case.duration)
    chunks = case.build(threads=2)
    chunks.step()
    chunks.step(7)
    chunks.run_until(case.duration / 3)
    chunks.step(101)
    chunks.run_until(case.duration)
    chunks.run_until(case.duration)  # there already: nothing
    assert whole.steps == chunks.steps == result.summary["steps"]
    assert whole.time == chunks.time == result.summary["simulated_time"]
    for read in ("positions", "velocities", "angular_velocities", "orientations", "forces"):
        a, b = getattr(whole, read)(), getattr(chunks, read)()
        assert a.dtype == np.float64 and a.tobytes() == b.tobytes(), read
    assert whole.kinetic_energy() == result.summary["kinetic_energy"]
    assert whole.wall_forces()[0].tolist() == result.summary["walls"][0]["force"]
    # The last rows of states.csv (numbers written to round-trip) are the state at the end.
    states = result.states()
    last = states["t"] == states["t"].max()
    assert states["t"][last][0] == whole.time
    order = np.argsort(states["id"][last])
    xyz = np.stack([states[c][last] for c in ("x", "y", "z")], axis=1)[order]
    assert xyz.tobytes() == whole.positions()[np.argsort(whole.body_ids())].tobytes()
    q = np.stack([states[c][last] for c in ("qw", "qx", "qy", "qz")], axis=1)[order]
    assert q.tobytes() == whole.orientations()[np.argsort(whole.body_ids())].tobytes()


def test_the_state_arrays_have_their_documented_shapes_and_types(balls):
    sim = repose.Case.from_file(balls).build(threads=1)
    sim.step(10)
    n = sim.particles
    assert sim.positions().shape == (n, 3)
    assert sim.velocities().shape == (n, 3)
    assert sim.angular_velocities().shape == (n, 3)
    q = sim.orientations()
    assert q.shape == (n, 4) and np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert sim.masses().shape == (n,) and sim.radii().shape == (sim.spheres,)
    assert sim.radii().tolist() == [0.005] * 3
    assert sim.body_ids().dtype == np.uint32 and sorted(sim.body_ids().tolist()) == [0, 1, 2]
    assert sim.sphere_bodies().dtype == np.uint32
    assert sim.contact_pairs().shape[1] == 2 and sim.contact_pairs().dtype == np.uint32
    assert sim.wall_forces().shape == (1, 3) and sim.wall_names == ["plate"]
    # Copies: changing one changes nothing else.
    p = sim.positions()
    p[:] = 0.0
    assert not np.array_equal(sim.positions(), p)


def test_stop_at_and_resume_give_the_bits_of_one_run(balls, tmp_path):
    case = repose.Case.from_file(balls)
    whole = repose.run(case, out=tmp_path / "whole", threads=1)
    first = repose.run(case, out=tmp_path / "split", threads=1, stop_at=case.duration / 2)
    assert first.interrupted == "stop_at" and first.status == "interrupted"
    second = repose.run(case, out=tmp_path / "split", threads=1, resume=True)
    assert second.status == "completed"
    for key in ("steps", "simulated_time", "kinetic_energy", "walls"):
        assert second.summary[key] == whole.summary[key], key
    assert (tmp_path / "split/states.csv").read_bytes() == (
        tmp_path / "whole/states.csv"
    ).read_bytes()


def test_ctrl_c_stops_a_run_with_a_checkpoint_and_raises_keyboard_interrupt(balls, tmp_path):
    case = repose.Case.from_file(balls)
    case.set("simulation.duration", 30.0)  # far longer than the test waits
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        repose.run(case, out=tmp_path / "out", threads=1)
    assert time.monotonic() - started < 20
    summary = json.loads((tmp_path / "out/summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["interrupted_by"] == "SIGINT"
    assert list((tmp_path / "out/checkpoints").iterdir())
    # The same call with resume=True goes on from there.
    case.set("simulation.duration", summary["simulated_time"] + 0.01)
    with pytest.raises(repose.ResumeError):  # another case: the duration changed
        repose.run(case, out=tmp_path / "out", threads=1, resume=True)


def test_ctrl_c_stops_stepping_between_two_steps(balls):
    sim = repose.Case.from_file(balls).build(threads=1)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sim.step(10**12)
    steps = sim.steps
    assert 0 < steps < 10**12
    sim.step(3)
    assert sim.steps == steps + 3


def test_a_run_releases_the_gil(balls, tmp_path):
    """Another Python thread goes on while a run runs."""
    case = repose.Case.from_file(balls)
    case.set("simulation.duration", 2.0)
    counts = []
    stop = threading.Event()

    def count():
        n = 0
        while not stop.is_set():
            n += 1
            if n % 1000 == 0:
                counts.append(time.monotonic())

    t = threading.Thread(target=count)
    t.start()
    started = time.monotonic()
    repose.run(case, out=tmp_path / "out", threads=1)
    ended = time.monotonic()
    stop.set()
    t.join()
    during = [c for c in counts if started < c < ended]
    assert ended - started > 0.05
    assert len(during) > 10, (len(during), ended - started)


def test_runs_in_threads_each_give_the_bits_of_a_run_alone(balls, tmp_path):
    case = repose.Case.from_file(balls)
    alone = repose.run(case, out=tmp_path / "alone", threads=1)
    results = {}

    def go(i):
        results[i] = repose.run(case, out=tmp_path / f"t{i}", threads=1)

    threads = [threading.Thread(target=go, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(results) == [0, 1, 2], "a thread's run raised"
    for r in results.values():
        assert r.summary["kinetic_energy"] == alone.summary["kinetic_energy"]
        assert (r.out_dir / "states.csv").read_bytes() == (
            tmp_path / "alone/states.csv"
        ).read_bytes()


def test_an_unstable_run_raises_with_its_result(balls, tmp_path):
    case = repose.Case.from_file(balls)
    # A ball thrown into the plate faster than the time step can follow (at 2000 m/s it would
    # pass the plate between two steps).
    case.set("particles[0].velocity", [0.0, 0.0, -50.0])
    with pytest.raises(repose.UnstableRunError) as raised:
        repose.run(case, out=tmp_path / "out", threads=1)
    result = raised.value.result
    assert result.status.startswith("unstable") and "overlap with wall 'plate'" in result.status
    assert json.loads((tmp_path / "out/summary.json").read_text())["status"] == result.status
    # Stepped, the same case raises the same error at the step that failed.
    sim = case.build(threads=1)
    with pytest.raises(repose.UnstableRunError, match="overlap with wall 'plate'"):
        sim.run_until(case.duration)
    assert sim.steps == result.summary["steps"]


def test_bad_arguments_raise_python_exceptions(balls, tmp_path):
    case = repose.Case.from_file(balls)
    with pytest.raises(ValueError, match="threads must be at least 1"):
        repose.run(case, out=tmp_path / "a", threads=0)
    with pytest.raises(ValueError, match="stop_at"):
        repose.run(case, out=tmp_path / "a", stop_at=float("nan"))
    with pytest.raises(OverflowError):
        repose.run(case, out=tmp_path / "a", threads=-1)
    with pytest.raises(repose.ResumeError, match="cannot resume"):
        repose.run(case, out=tmp_path / "empty", resume=True)
    with pytest.raises(TypeError):
        repose.run(case, out=tmp_path / "a", threads="two")
    with pytest.raises(repose.CaseError):
        repose.run(tmp_path / "no-such-case.toml")
    sim = case.build(threads=1)
    with pytest.raises(OverflowError):
        sim.step(-1)
    with pytest.raises(ValueError):
        sim.run_until(float("inf"))
    with pytest.raises(ValueError, match="threads must be at least 1"):
        case.build(threads=0)
    # An output folder that is a file: an OSError, not a crash.
    (tmp_path / "file").write_text("")
    with pytest.raises(OSError):
        repose.run(case, out=tmp_path / "file", threads=1)


def test_an_experiment_cannot_be_stepped():
    from conftest import ROOT

    case = repose.Case.from_file(ROOT / "cases/tests/rotating-drum.toml")
    assert case.experiment == "rotating_drum"
    with pytest.raises(ValueError, match="only repose.run runs"):
        case.build()


def _rss_pages() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1])


def test_two_hundred_runs_do_not_grow_the_resident_memory(balls, tmp_path):
    """200 runs of a tiny case in one process: the resident memory after the first ten grows
    by less than 5 %."""
    case = repose.Case.from_file(balls)
    case.set("simulation.duration", 0.002)
    for i in range(200):
        if i == 10:
            after_ten = _rss_pages()
        result = repose.run(case, out=tmp_path / "out", threads=2)
        sim = case.build(threads=1)
        sim.step(5)
        sim.positions()
        assert result.status == "completed"
    grown = _rss_pages() / after_ten - 1.0
    assert grown < 0.05, f"resident memory grew by {100 * grown:.1f} %"


def test_a_checkpoint_of_a_stepped_simulation_resumes_with_the_same_bits(balls, tmp_path):
    case = repose.Case.from_file(balls)
    whole = case.build(threads=1)
    whole.run_until(case.duration)
    first = case.build(threads=2)
    first.run_until(case.duration / 2)
    path = first.checkpoint(tmp_path / "ck")
    assert path.parent == tmp_path / "ck/checkpoints" and path.exists()
    for source in (path, tmp_path / "ck"):  # the file, or the folder's newest
        again = case.resume(source, threads=1)
        assert again.steps == first.steps and again.time == first.time
        again.run_until(case.duration)
        assert again.steps == whole.steps
        for read in ("positions", "velocities", "angular_velocities", "orientations"):
            assert getattr(again, read)().tobytes() == getattr(whole, read)().tobytes(), read
    other = case.copy()
    other.set("simulation.seed", 5)
    with pytest.raises(repose.ResumeError, match="case differs"):
        other.resume(path)
    with pytest.raises(repose.ResumeError, match="no complete checkpoint"):
        case.resume(tmp_path)
    (tmp_path / "junk.ckpt").write_bytes(b"not a checkpoint")
    with pytest.raises(repose.ResumeError, match="not a repose checkpoint"):
        case.resume(tmp_path / "junk.ckpt")


def test_a_stepped_checkpoint_refuses_a_particle_file_changed_since(balls, tmp_path):
    """A stepped simulation's checkpoint records what its case's files held, as `repose run`'s
    does: a particle file changed between `checkpoint` and `resume` (the case text the same) is
    refused, naming it; put back, the resume goes on."""
    row = "x,y,z,vx,vy,vz,wx,wy,wz,radius\n0.05,0,{z},0,0,0,0,0,0,0.005\n"
    bed = tmp_path / "bed.csv"
    bed.write_text(row.format(z=0.02))
    text = Path(balls).read_text()
    text += '\n[[particle_files]]\nfile = "bed.csv"\nmaterial = "glass"\n'
    case = repose.Case.from_toml(text, base_dir=tmp_path, name="bed")
    sim = case.build(threads=1)
    sim.run_until(case.duration / 2)
    path = sim.checkpoint(tmp_path / "ck")
    bed.write_text(row.format(z=0.03))
    moved = repose.Case.from_toml(text, base_dir=tmp_path, name="bed")
    with pytest.raises(repose.ResumeError, match="bed.csv.*changed"):
        moved.resume(path)
    bed.write_text(row.format(z=0.02))
    again = repose.Case.from_toml(text, base_dir=tmp_path, name="bed").resume(path, threads=1)
    assert again.steps == sim.steps


def test_a_run_s_checkpoint_resumes_as_a_simulation(balls, tmp_path):
    case = repose.Case.from_file(balls)
    whole = repose.run(case, out=tmp_path / "whole", threads=1)
    repose.run(case, out=tmp_path / "split", threads=1, stop_at=case.duration / 2)
    sim = case.resume(tmp_path / "split", threads=1)
    sim.run_until(case.duration)
    assert sim.kinetic_energy() == whole.summary["kinetic_energy"]
    assert sim.wall_forces()[0].tolist() == whole.summary["walls"][0]["force"]


def test_a_rust_panic_becomes_a_python_exception():
    from repose import _repose

    with pytest.raises(RuntimeError, match="repose panicked: on purpose"):
        _repose._panic("on purpose")
    # Outside a run's guard pyo3 turns it into its PanicException (a BaseException).
    with pytest.raises(BaseException, match="outside") as raised:
        _repose._panic("outside", guarded=False)
    assert type(raised.value).__name__ == "PanicException"
    # The interpreter and the module go on.
    assert repose.cores() >= 1
