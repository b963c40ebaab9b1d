"""Calibrates the glass-steel restitution e and rolling friction mu_roll of the ball-on-plate pair
(docs/validation.md, "A real DEM calibration") with GrainLearning, running each sample with repose
in this process.

    pip install ./python grainlearning
    python examples/python/grainlearning_ball_on_plate.py      # from the repository's root

The targets are those of studies/ball-bayes.toml: the apex of a dropped ball's first rebound and
the distance a launched ball rolls to rest, from runs at e = 0.7, mu_roll = 0.02. A few minutes
on two cores. Not run by CI (GrainLearning is not installed there).
"""

from pathlib import Path

from grainlearning import BayesianCalibration

import repose
import repose.grainlearning

ROOT = Path(__file__).resolve().parents[2]
APEX = 0.019482145090993656  # [m], the run at e = 0.7, mu_roll = 0.02
DISTANCE = 0.0356771691048129  # [m]


def main() -> None:
    run_sim = repose.grainlearning.callback(
        {
            "drop": ROOT / "cases/calibration/ball-drop.toml",
            "roll": ROOT / "cases/calibration/ball-roll.toml",
        },
        parameters={
            "e": "interactions[glass,steel].restitution",
            "mu_roll": "interactions[glass,steel].rolling_friction",
        },
        responses=[("drop", "measurements.apex"), ("roll", "measurements.distance")],
        out="gl-ball-on-plate",
        threads=1,
    )
    calibration = BayesianCalibration.from_dict(
        {
            "num_iter": 4,
            "callback": run_sim,
            "system": {
                "param_names": ["e", "mu_roll"],
                "param_min": [0.3, 0.01],
                "param_max": [0.9, 0.05],
                "num_samples": 12,
                "obs_names": ["apex", "distance"],
                "obs_data": [[APEX], [DISTANCE]],
                "ctrl_name": "test",
                "ctrl_data": [1.0],
                "sim_name": "ball-on-plate",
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
    e, mu_roll = calibration.get_most_prob_params()
    print(f"most probable: e = {e:.4f} (truth 0.7), mu_roll = {mu_roll:.5f} (truth 0.02)")
    for iteration, sample, values, why in run_sim.failures:
        print(f"iteration {iteration}, sample {sample} {values} failed: {why}")


if __name__ == "__main__":
    main()
