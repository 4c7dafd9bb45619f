"""The README's main job with the default noise, judged by ground truth: the map stays true.

The default room, two coordinated robots, seed 0, default noise and the default estimator
(``walls``), on the loopback bus (``test_sim_command.py`` runs the same job over real LCM with
noise off). The localisation issue's figures for this run: finished, false-free <= 1 % and
coverage >= 0.95; and every robot's estimate much truer than its raw odometry, in position and
in heading (``stats.json``'s ``per_robot[].pose_error``), each walk adding under a centimetre
(``per_robot[].walk_error``).
"""

from __future__ import annotations

import pytest

from bt_nao.localisation import DEFAULT_ESTIMATOR
from bt_nao.tools.sim_run import SimOptions, run_sim


@pytest.mark.slow
def test_the_main_job_with_default_noise_keeps_the_map_true(tmp_path) -> None:
    run = run_sim(SimOptions(bus="loopback", quiet=True, out=str(tmp_path / "run")))
    stats = run.stats
    assert stats["noise_level"] == "default" and stats["estimator"] == DEFAULT_ESTIMATOR == "walls"
    assert stats["finished"], stats["per_robot"]
    assert stats["false_free_rate"] <= 0.01, stats["false_free_rate"]
    assert stats["coverage"] >= 0.95, stats["coverage"]
    for robot in stats["per_robot"]:
        estimate, odometry = robot["pose_error"]["estimate"], robot["pose_error"]["odometry"]
        assert estimate["rms_m"] < 0.25 * odometry["rms_m"], robot["pose_error"]
        assert estimate["rms_deg"] < 0.25 * odometry["rms_deg"], robot["pose_error"]
        assert estimate["rms_deg"] < 1.0, robot["pose_error"]
        # where the error comes from: each walk adds a few millimetres (measured 4.0 / 4.5 and
        # 3.1 / 2.6 mm RMS along / across for this run's two robots)
        walks = robot["walk_error"]
        assert walks["walks"] > 100 and walks["along_rms_m"] < 0.01 and walks["across_rms_m"] < 0.01, walks
