"""``bench``: every rate measured and the ratios consistent (no test on wall-clock speed)."""

import json
import math
import subprocess
import sys


def test_bench_quick_json():
    res = subprocess.run(
        [sys.executable, "-m", "bbmujoco", "bench", "--quick", "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr
    rates = json.loads(res.stdout)
    keys = (
        "mj_step_per_s",
        "callback_motor_steps_per_s",
        "closed_loop_steps_per_s",
        "batch_steps_per_s",
        "ode_steps_per_s",
        "render_fps",
        "real_time_factor",
    )
    assert all(rates[k] > 0 for k in keys)
    assert math.isclose(
        rates["closed_loop_over_mj_step"], rates["closed_loop_steps_per_s"] / rates["mj_step_per_s"]
    )
    assert math.isclose(
        rates["batch_over_mj_step"], rates["batch_steps_per_s"] / rates["mj_step_per_s"]
    )
    assert math.isclose(rates["real_time_factor"], rates["closed_loop_steps_per_s"] * 0.001)
