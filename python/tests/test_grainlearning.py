"""The GrainLearning callback: with a stand-in for GrainLearning's calibration object (always),
and with GrainLearning itself where it is installed."""

import types
from pathlib import Path

import numpy as np
import pytest

import repose
import repose.grainlearning


class FakeSystem:
    """What the callback reads of GrainLearning 2.0.5's `DynamicSystem`."""

    def __init__(self, param_names, param_data):
        self.param_names = param_names
        self.param_data = np.asarray(param_data, dtype=float)
        self.sim_data = None

    def set_sim_data(self, data):
        self.sim_data = np.array(data)


def test_the_callback_runs_each_sample_and_hands_back_one_value_per_response(balls, tmp_path):
    case = repose.Case.from_file(balls)
    run_sim = repose.grainlearning.callback(
        case,
        parameters={"e": "interactions[glass,steel].restitution", "mu": "interactions[glass,glass].sliding_friction"},
        responses=["kinetic_energy", "walls[0].force[2]"],
        out=tmp_path / "gl",
        threads=1,
    )
    system = FakeSystem(["e", "mu"], [[0.5, 0.3], [0.9, 0.5], [1.5, 0.5]])  # 1.5 cannot run
    calib = types.SimpleNamespace(system=system, curr_iter=2)
    run_sim(calib)
    assert system.sim_data.shape == (3, 2, 1)
    # Each sample is the run of the case with its values.
    alone = case.copy()
    alone.update(
        {"interactions[glass,steel].restitution": 0.9, "interactions[glass,glass].sliding_friction": 0.5}
    )
    expected = repose.run(alone, out=tmp_path / "alone", threads=1)
    assert system.sim_data[1, 0, 0] == expected.summary["kinetic_energy"]
    assert system.sim_data[1, 1, 0] == expected.summary["walls"][0]["force"][2]
    assert (tmp_path / "gl/iter2/sample0001/summary.json").exists()
    # The sample that cannot run gets the value the likelihood rejects, and is listed.
    assert system.sim_data[2].tolist() == [[repose.grainlearning.FAILED_VALUE]] * 2
    assert [(f[0], f[1]) for f in run_sim.failures] == [(2, 2)]
    assert "restitution" in run_sim.failures[0][3]


def test_a_response_the_run_does_not_give_fails_only_its_sample(balls, tmp_path):
    run_sim = repose.grainlearning.callback(
        balls, parameters={"e": "interactions[glass,steel].restitution"},
        responses=["no.such.response"], out=tmp_path / "gl", threads=1, failed_value=-1.0,
    )
    system = FakeSystem(["e"], [[0.5]])
    run_sim(types.SimpleNamespace(system=system, curr_iter=0))
    assert system.sim_data.tolist() == [[[-1.0]]]
    with pytest.raises(ValueError, match="no key path"):
        run_sim(types.SimpleNamespace(system=FakeSystem(["mu"], [[0.1]]), curr_iter=0))


def test_grainlearning_calibrates_the_restitution_with_the_callback(balls, tmp_path):
    """GrainLearning 2.0.5 itself, where it is installed: two iterations over the restitution of
    the balls on the plate, observed as the kinetic energy and the highest ball's centre of a
    0.15 s run with e = 0.7 (in 0.06 s no ball has reached the plate yet; GrainLearning scales its
    errors by the spread of the observations, so it needs at least two that differ)."""
    gl = pytest.importorskip("grainlearning")
    text = Path(balls).read_text().replace("duration = 0.06", "duration = 0.15")
    text += '\n[[measurements]]\nname = "top"\nfield = "z"\nacross = "max"\n'
    case = repose.Case.from_toml(text, base_dir=Path(balls).parent, name="balls")
    truth = case.copy()
    truth.set("interactions[glass,steel].restitution", 0.7)
    observed = repose.run(truth, out=tmp_path / "truth", threads=1).summary
    run_sim = repose.grainlearning.callback(
        case, parameters={"e": "interactions[glass,steel].restitution"},
        responses=["kinetic_energy", "measurements.top"], out=tmp_path / "gl", threads=1,
    )
    calibration = gl.BayesianCalibration.from_dict(
        {
            "num_iter": 2,
            "callback": run_sim,
            "system": {
                "param_min": [0.3],
                "param_max": [0.95],
                "param_names": ["e"],
                "num_samples": 8,
                "obs_names": ["kinetic_energy", "top"],
                "ctrl_name": "u",
                "obs_data": [[observed["kinetic_energy"]], [observed["measurements"]["top"]]],
                "ctrl_data": [1.0],
                "sim_name": "balls",
                "sigma_tol": 0.01,
            },
            "inference": {
                "Bayes_filter": {"ess_target": 0.3},
                "sampling": {"max_num_components": 1, "random_state": 0},
            },
            "save_fig": -1,
        }
    )
    calibration.run()
    (e,) = calibration.get_most_prob_params()
    assert run_sim.failures == []
    # The truth is e = 0.7; the kinetic energy alone moves by a fifth between 0.5 and 0.7.
    assert 0.6 <= e <= 0.8, e
    # Each iteration's samples were run by repose, into folders of their own.
    assert (tmp_path / "gl/iter1/sample0007/summary.json").exists()
