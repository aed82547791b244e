"""The command line as a user runs it: outputs, and one-line errors with exit status 2."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_runner import run_in_process

from bbmujoco.cli import main
from bbmujoco.simulation.run import Run

ROOT = Path(__file__).resolve().parent.parent


def refused(res, message, *outputs):
    """A user's mistake: exit 2, one line naming it, no traceback, none of ``outputs`` left."""
    assert res.returncode == 2, res.stderr
    assert message in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    assert not any(path.exists() for path in outputs)
    return True


def run_cli(*args, cwd=None):
    """The command line in-process; in a real process when it must run in folder ``cwd``."""
    if cwd is None:
        return run_in_process(*args)
    return subprocess.run(
        [sys.executable, "-m", "bbmujoco", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


@pytest.mark.parametrize("model", ["mujoco", "ode"])
def test_simulate_writes_the_run(tmp_path, model):
    out = tmp_path / "run.npz"
    assert (
        main(
            [
                "simulate",
                "--model",
                model,
                "--voltage",
                "0",
                "--r0",
                "0.5",
                "--duration",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    run = Run.load(out)
    assert run.x.shape == (run.t.size, 4) and run.u.shape == run.t.shape
    assert np.all(np.diff(run.t) <= 0.01 + 1e-12)  # 100 Hz or finer
    assert 2.0 < run.t_ball_off < 3.0  # E2: the ball rolls off the free end
    assert run.t[-1] == pytest.approx(3.0)  # and the run goes on to T
    with np.load(out) as z:
        assert set(z.files) >= {"t", "x", "u", "t_ball_off"}


def test_ball_on_the_beam_has_nan_t_ball_off(tmp_path):
    out = tmp_path / "r.npz"
    assert (
        main(
            [
                "simulate",
                "--model",
                "ode",
                "--voltage",
                "0.6877",
                "--duration",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert np.isnan(Run.load(out).t_ball_off)


def test_python_dash_m_and_ball_off_message(tmp_path):
    res = run_cli("simulate", "--model", "ode", "--duration", "3", "--out", str(tmp_path / "a.npz"))
    assert res.returncode == 0, res.stderr
    assert "the ball left the beam at t = 2.4" in res.stdout


def test_version_prints_the_installed_version():
    """``--version`` prints the package's version, the one the installed metadata holds."""
    import importlib.metadata

    res = run_cli("--version", cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert res.stdout == f"bbmujoco {importlib.metadata.version('bbmujoco')}\n"


@pytest.mark.parametrize("chosen, expected", [(None, "1"), ("3", "3")])
def test_import_chooses_one_blas_thread_unless_the_user_chose(chosen, expected):
    """docs/speed.md: one OpenBLAS thread per process, set before numpy loads it."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if chosen is not None:
        env["OPENBLAS_NUM_THREADS"] = chosen
    code = (
        "import bbmujoco, os, sys; "
        "print(os.environ['OPENBLAS_NUM_THREADS'], 'numpy' in sys.modules)"
    )
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert res.stdout.split() == [expected, "False"], res.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["--voltage", "nan"], "--voltage: must be finite"),
        (["--voltage", "inf"], "--voltage: must be finite"),
        (["--r0", "1.5"], "--r0 must be in [0, 1.0] m"),
        (["--r0", "-0.1"], "--r0 must be in [0, 1.0] m"),
        (["--duration", "-1"], "--duration: must be in [0.01, 86400] s"),
        (["--dt", "0.003"], "divide 0.01 s (10 ms)"),
        (["--dt", "1e-300"], "--dt must be at least 1e-05 s"),
        (["--dt", "1e-311"], "--dt must be at least 1e-05 s"),  # a subnormal: grid / dt is inf
        (["--model", "foo"], "invalid choice: 'foo'"),
        (["--params", "PARAMS_NEG"], "parameter ball_mass must be in [0.0001, 100], got -0.1"),
        (["--params", "PARAMS_UNKNOWN"], "unknown parameter 'beam_colour'"),
    ],
)
def test_bad_input_one_line_exit_2_no_file(tmp_path, args, message):
    neg = tmp_path / "neg.toml"
    neg.write_text("ball_mass = -0.1\n")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text('beam_colour = "red"\n')
    args = [{"PARAMS_NEG": str(neg), "PARAMS_UNKNOWN": str(unknown)}.get(a, a) for a in args]
    out = tmp_path / "out.npz"
    res = run_cli("simulate", "--model", "ode", "--duration", "0.5", "--out", str(out), *args)
    assert refused(res, message, out)


@pytest.mark.parametrize(
    "flag, target, message",
    [
        ("--out", "missing_dir/out.npz", "does not exist"),
        ("--out", "a_file/out.npz", "does not exist"),
        ("--out", ".", "is a folder"),
        ("--out", "/proc/x.npz", "takes no new file"),  # os.access says yes here, as root
        ("--video", "/proc/x.mp4", "takes no new file"),
    ],
)
def test_unwritable_output_is_refused_before_running(tmp_path, flag, target, message):
    """Refused when parsed: the long simulation never starts (a day of simulated time)."""
    (tmp_path / "a_file").write_text("not a folder")
    path = target if target.startswith("/") else str(tmp_path / target)
    out = ["--out", str(tmp_path / "run.npz")] if flag == "--video" else []
    res = run_cli("simulate", "--model", "ode", "--duration", "86400", *out, flag, path)
    assert res.returncode == 2 and f"argument {flag}: " in res.stderr and message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_trim_and_linearize_json(tmp_path):
    import json

    res = run_cli("trim", "--model", "mujoco", "--r", "0.5", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc) == {"model", "r", "u0", "x0"} and doc["u0"] == pytest.approx(0.68772, rel=1e-3)
    res = run_cli("linearize", "--model", "ode", "--r", "0.5", "--json")
    doc = json.loads(res.stdout)
    assert set(doc) >= {"model", "r", "u0", "x0", "A", "B", "eigenvalues"}
    assert np.array(doc["A"]).shape == (4, 4) and np.array(doc["B"]).shape == (4, 1)
    assert max(e[0] for e in doc["eigenvalues"]) == pytest.approx(0.68, abs=0.01)


@pytest.mark.parametrize("command", ["trim", "linearize"])
@pytest.mark.parametrize("r", ["0", "1", "1.5", "-0.2"])
def test_trim_outside_the_beam_exit_2(command, r):
    res = run_cli(command, "--model", "ode", "--r", r)
    assert refused(res, "r must be in (0, 1.0) m")


def test_simulate_linear_model(tmp_path):
    out = tmp_path / "lin.npz"
    assert (
        main(
            [
                "simulate",
                "--model",
                "linear",
                "--r-lin",
                "0.5",
                "--voltage",
                "0.6677",
                "--duration",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    run = Run.load(out)
    assert run.meta["model"] == "linear" and run.x[-1, 0] < 0


def test_design_json_reproduces_the_published_gain():
    import json

    res = run_cli(
        "design", "--model", "ode", "--r", "0.5", "--q", "1,0,4,0", "--rho", "0.1", "--json"
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert {"K", "L", "closed_loop_eigenvalues", "observer_eigenvalues", "model", "r"} <= set(doc)
    np.testing.assert_allclose(doc["K"], [3.5229, 0.23233, -6.6108, -14.586], rtol=1e-3)
    assert np.array(doc["L"]).shape == (4, 2)
    assert all(re < 0 for re, _ in doc["closed_loop_eigenvalues"] + doc["observer_eigenvalues"])


def test_simulate_lqg_writes_measurements_and_estimates(tmp_path):
    out = tmp_path / "lqg.npz"
    args = [
        "simulate",
        "--model",
        "ode",
        "--controller",
        "lqg",
        "--r0",
        "0.5",
        "--ref",
        "0.5,0.7@1",
        "--noise",
        "0.01",
        "--seed",
        "2",
        "--duration",
        "3",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    run = Run.load(out)
    assert {"r_ref", "y", "x_hat"} <= set(run.extra)
    assert run.extra["x_hat"].shape == run.x.shape and run.extra["y"].shape == (run.t.size, 2)
    assert run.extra["r_ref"][0] == 0.5 and run.extra["r_ref"][-1] == 0.7
    assert np.abs(run.u).max() <= 4.0  # saturated at 4 V by default in closed loop


@pytest.mark.parametrize(
    "args, message",
    [
        (["--rho", "0"], "rho must be > 0, got 0"),
        (["--rho", "-2"], "rho must be > 0"),
        (["--q", "1,0,4"], "q must have shape (4,)"),
        (["--q", "1,0,-4,0"], "q entries must be >= 0"),
        (["--q", "1,0,nan,0"], "q"),
        (["--ref", "1.0"], "reference 1.0 m must be in (0, 1.0) m"),
        (["--ref", "0.5,0.9@x"], "is not R or R@T"),
        (["--r-lin", "1.2"], "--r-lin must be in (0, 1.0) m"),
        (["--noise", "-0.1"], "--noise must be in [0, 1]"),
        (["--saturation", "-1"], "--saturation must be >= 0"),
        (["--dt", "0.005", "--noise", "0.01"], "divide 0.002 s (the 10 ms control period"),
        (["--dt", "0.003", "--noise", "0.01"], "divide 0.002 s"),
        (["--noise", "1e300"], "--noise must be in [0, 1]"),
        (["--duration", "0.001"], "--duration: must be in [0.01, 86400] s"),
        (["--duration", "1e9"], "--duration: must be in [0.01, 86400] s"),
        (["--seed", "-1"], "--seed: must be >= 0"),
        (["--video", "VIDEO", "--fps", "0"], "the frame rate must be in [1, 240] fps, got 0"),
        (["--video", "VIDEO", "--camera", "side"], "unknown camera 'side'"),
        (["--video", "VIDEO", "--size", "4000x2000"], "exceeds the offscreen buffer"),
        (["--ref", "0.5,0.4@-1"], "needs a finite R and T >= 0"),
        (["--ref", "0.5@1,0.6@1"], "increasing T"),
        (["--ref", "0.5,0.6"], "increasing T"),
        (["--ref", ""], "is not R or R@T"),
    ],
)
def test_bad_closed_loop_input_exit_2(tmp_path, args, message):
    out, video = tmp_path / "out.npz", tmp_path / "v.mp4"
    args = [str(video) if a == "VIDEO" else a for a in args]
    res = run_cli(
        "simulate",
        "--model",
        "ode",
        "--controller",
        "lqr",
        "--duration",
        "0.5",
        "--out",
        str(out),
        *args,
    )
    assert refused(res, message, out, video)


def test_a_coarser_step_that_divides_the_grid_runs(tmp_path):
    out = tmp_path / "coarse.npz"
    assert (
        main(
            [
                "simulate",
                "--model",
                "mujoco",
                "--controller",
                "lqr",
                "--noise",
                "0.01",
                "--dt",
                "0.002",
                "--duration",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert Run.load(out).meta["timestep"] == 0.002


def test_a_reference_schedule_starting_later_holds_r0_first():
    from bbmujoco.cli.arguments import reference_items
    from bbmujoco.simulation.reference import Reference

    ref = Reference.schedule(reference_items("0.8@2,0.3@6"), initial=0.5)
    assert [float(ref.at(t)) for t in (0.0, 1.99, 2.0, 5.0, 6.5)] == [0.5, 0.5, 0.8, 0.8, 0.3]


@pytest.mark.parametrize(
    "times, values, message",
    [
        ((), (), "as many times as values, at least one"),
        ((0.0, 1.0), (0.5,), "as many times as values"),
        ((1.0,), (0.5,), "must start at 0 s"),
        ((0.0, 2.0, 2.0), (0.5, 0.6, 0.7), "increase strictly"),
        ((0.0, float("nan")), (0.5, 0.6), "must be finite"),
    ],
)
def test_a_bad_reference_schedule_is_a_typed_error(times, values, message):
    from bbmujoco.errors import InvalidReference
    from bbmujoco.simulation.reference import Reference

    with pytest.raises(InvalidReference, match=message):
        Reference(times, values)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--wave", "0"], "--wave: must be >= 1"),
        (["--wave", "-3"], "--wave: must be >= 1"),
        (["--settle", "-1"], "--settle must be >= 0"),
        (["--seed", "-1"], "--seed: must be >= 0"),
        (["--threads", "-1"], "--threads: must be >= 0"),
        (["--runs", "x"], "--runs: not an integer"),
        (["--runs", "1000000000000"], "--runs: must be <= 100000"),
        (["--noise", "1e300"], "--noise must be in (0, 1]"),
    ],
)
def test_bad_covariance_flags(args, message):
    res = run_cli("covariance", "--model", "ode", "--runs", "4", "--duration", "6", *args)
    assert refused(res, message)


def test_runs_record_the_kinematics_that_ran(tmp_path):
    runs = {}
    for model, extra in (("mujoco", []), ("ode", ["--kinematics", "exact"]), ("linear", [])):
        out = tmp_path / f"{model}.npz"
        assert (
            main(["simulate", "--model", model, "--duration", "0.5", "--out", str(out), *extra])
            == 0
        )
        runs[model] = Run.load(out).meta["kinematics"]
    assert runs == {"mujoco": "exact", "ode": "exact", "linear": "closed-form"}


def test_a_coarse_step_is_fine_without_noise(tmp_path):
    out = tmp_path / "coarse.npz"
    assert (
        main(["simulate", "--model", "ode", "--dt", "0.005", "--duration", "1", "--out", str(out)])
        == 0
    )


@pytest.mark.slow  # over 2 s: the dev loop skips it
@pytest.mark.parametrize("model", ["mujoco", "ode"])
def test_a_diverging_simulation_says_so_in_one_line(tmp_path, model):
    """MuJoCo's own warning reaches our one line; nothing lands in the working folder."""
    volts = "1e5" if model == "mujoco" else "1e9"  # 1e5 V: MuJoCo's accelerations blow up
    res = run_cli(
        "simulate",
        "--model",
        model,
        "--voltage",
        volts,
        "--duration",
        "1",
        "--out",
        "div.npz",
        cwd=tmp_path,
    )
    assert res.returncode == 1
    assert res.stderr.startswith("bbmujoco: the simulation diverged")
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    if model == "mujoco":
        assert "MuJoCo warned" in res.stderr and "Nan, Inf or huge value" in res.stderr
    assert list(tmp_path.iterdir()) == []  # no run file, no MUJOCO_LOG.TXT


def test_simulate_runs_a_users_class_from_a_file_as_score_does(tmp_path):
    """simulate names controllers through the one resolver: a file path's class runs too."""
    spec = f"{ROOT / 'examples' / 'pd_cascade.py'}:PdCascade"
    out = tmp_path / "pd.npz"
    res = run_in_process(
        "simulate", "--controller", spec, "--r0", "0.3", "--ref", "0.6", "--duration", "6",
        "--out", out,
    )
    assert res.returncode == 0, res.stderr
    run = Run.load(out)
    # the cascade carries the ball from 0.3 m to the reference, less a PD's few-cm offset
    assert abs(run.x[-1, 2] - 0.6) < 0.04
    assert run.meta["controller"] == spec and run.meta["estimator"] is None
