"""``bench``: every rate measured and each ratio within what the physics allows (no test on
wall-clock speed)."""

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # runs the bench's command line


def test_bench_quick_json():
    """On the BB01 (the README's commands run the report's rig's bench): every rate, and
    the positions it runs at follow the beam's length."""
    res = subprocess.run(
        [sys.executable, "-m", "bbmujoco", "bench", "--rig", "bb01", "--quick", "--json"],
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
        "render_fps_bare",
        "real_time_factor",
        "mpc_solve_ms_median",
        "mpc_solve_ms_p99",
        "physics_ms_per_period",
        "mpc_p99_and_physics_over_period",
        "nmpc_solve_ms_median",
        "nmpc_solve_ms_p99",
        "nmpc_p99_over_period",
    )
    assert all(rates[k] > 0 for k in keys)
    # what the physics allows, whatever the machine: the closed loop and the callback motor
    # add work to the same stepping (a closed loop that skipped physics would run several
    # times faster), the batch cannot beat one core per thread. The bound leaves room for
    # noise, the same half of each bound: the suite runs on both cores, and a burst of the
    # other worker's load can fall on the bare rounds of a quick bench (1.23 was seen once
    # for the closed loop, 2.62 for the batch on a loaded 2-core machine).
    assert 0 < rates["closed_loop_over_mj_step"] < 1.5
    assert 0 < rates["callback_over_native"] < 1.5
    assert 0 < rates["batch_over_mj_step"] < 1.5 * (os.cpu_count() or 1)
    # the batched ARS rollout: its batch's stepping is part of its time, so the physics alone
    # runs at least as fast as the whole iteration, and no faster than a core per thread,
    # against the nominal machine at rest and against bare stepping of the very same work
    assert rates["ars_physics_steps_per_s"] >= rates["ars_rollout_steps_per_s"] > 0
    assert rates["ars_physics_over_mj_step"] < 1.5 * (os.cpu_count() or 1)
    assert rates["ars_replay_steps_per_s"] > 0
    assert rates["ars_physics_over_replay"] < 1.5 * (os.cpu_count() or 1)
    assert rates["real_time_factor"] > 1  # 100 Hz control on 1 kHz physics, faster than life
    # the env runs the closed loop's very run with more Python around it: an env that
    # skipped physics would be several times faster (the claimed bound, 1.5, is measured
    # on a quiet machine, not asserted on a loaded one); a burst of the other worker's load
    # on the closed loop's rounds has put the ratio at 0.57; the physics is about three
    # quarters of the closed loop's period (it runs at 0.7-0.8x bare stepping), so an env
    # that skipped it would come out near 0.25-0.3
    assert 0.4 < rates["env_over_closed_loop_time"] < 4.0
    # the rig as built draws the machine and more geoms besides: it cannot render faster than
    # the machine alone (0.92-0.96 measured); the bound leaves the same room for noise
    assert 0 < rates["render_fps_ratio"] < 1.5
