"""Offscreen MP4 animation of runs (MUJOCO_GL=egl headless)."""

import re
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest
from cli_runner import run_in_process

from bbmujoco.cli import main
from bbmujoco.errors import UserError
from bbmujoco.rendering.replay import Replayer, frame_times
from bbmujoco.simulation.run import Run


@pytest.fixture(scope="module")
def closed_loop_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "lqr.npz"
    assert (
        main(
            [
                "simulate",
                "--model",
                "ode",
                "--controller",
                "lqr",
                "--r0",
                "0.2",
                "--ref",
                "0.8",
                "--duration",
                "6",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    return out


@pytest.mark.slow
def test_animate_a_6s_closed_loop_run(tmp_path, closed_loop_run):
    video = tmp_path / "lqr.mp4"
    assert (
        main(
            [
                "animate",
                str(closed_loop_run),
                "--out",
                str(video),
                "--fps",
                "20",
                "--size",
                "640x360",
            ]
        )
        == 0
    )
    frames = iio.imread(video, index=None)
    assert frames.shape[1:] == (360, 640, 3)
    assert abs(len(frames) - 6 * 20) <= 0.1 * 6 * 20  # duration x fps
    assert all(f.std() > 5 for f in frames[::20])  # not blank
    # the ball moves: the frames at the start and the end differ where the ball was
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 0.5


def test_the_ball_moves_in_the_rendered_frames(params):
    with Replayer(params, 320, 240, camera="front") as rep:
        a, b = rep.frame(0.0, 0.2, r_ref=0.5), rep.frame(0.0, 0.8, r_ref=0.5)
        c = rep.frame(0.0, 0.2, r_ref=0.5)
    assert np.abs(a.astype(int) - c).max() <= 1  # same pose, same pixels (to one level)
    changed = np.argwhere(np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 30)
    assert changed.size  # the ball moved: pixels changed at both places
    cols = changed[:, 1]
    assert cols.min() < 320 * 0.45 and cols.max() > 320 * 0.55


def test_a_ball_off_the_beam_falls_to_the_floor(params, tmp_path):
    out = tmp_path / "e2.npz"
    assert main(["simulate", "--model", "ode", "--duration", "4", "--out", str(out)]) == 0
    run = Run.load(out)
    with Replayer(params, 64, 64) as rep:
        times = frame_times(run, 30)
        balls = rep.ball_positions(run, times)
    after = times > run.t_ball_off + 0.5
    assert balls[after, 1].max() < -0.3  # fell below the gear towards the floor at -0.4
    assert balls[-1, 1] == pytest.approx(-0.4 + params.ball_radius)


@pytest.mark.parametrize(
    "text, message",
    [
        ("640", "--size: must be WIDTHxHEIGHT"),
        ("640x", "--size: must be WIDTHxHEIGHT"),
        ("axb", "--size: must be WIDTHxHEIGHT"),
        ("641x360", "frame size needs even width and height"),
        ("640x361", "frame size needs even width and height"),
        ("8x8", "frame size needs even width and height of at least 16 pixels"),
    ],
)
def test_bad_sizes(tmp_path, capsys, closed_loop_run, text, message):
    out = tmp_path / "x.mp4"
    assert main(["animate", str(closed_loop_run), "--out", str(out), "--size", text]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def _cli(*args, env=None):
    """The command line in-process; in a real process when it needs its own environment."""
    import os

    if env is None:
        return run_in_process(*args)
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run(
        [sys.executable, "-m", "bbmujoco", *args],
        capture_output=True,
        text=True,
        timeout=300,
        env=full_env,
    )


@pytest.mark.parametrize(
    "case, message",
    [
        ("missing", "does not exist"),
        ("malformed", "is not a readable .npz"),
        ("wrong_shape", "need t (N,), x (N, 4)"),
        ("camera", "unknown camera 'side'"),
        ("size", "the frame size needs even width and height"),
        ("folder", "output folder"),
    ],
)
def test_animate_bad_input_exit_2(tmp_path, closed_loop_run, case, message):
    run = str(closed_loop_run)
    out = tmp_path / "v.mp4"
    extra = []
    if case == "missing":
        run = str(tmp_path / "nope.npz")
    elif case == "malformed":
        run = str(tmp_path / "bad.npz")
        (tmp_path / "bad.npz").write_text("not a run")
    elif case == "wrong_shape":
        run = str(tmp_path / "shape.npz")
        np.savez(run, t=np.arange(3.0), x=np.zeros((3, 2)), u=np.zeros(3))
    elif case == "camera":
        extra = ["--camera", "side"]
    elif case == "size":
        extra = ["--size", "641x360"]
    elif case == "folder":
        out = tmp_path / "no" / "v.mp4"
    res = _cli("animate", run, "--out", str(out), *extra)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".v.mp4*"))


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_no_usable_opengl_names_the_package(tmp_path, closed_loop_run):
    res = _cli(
        "animate",
        str(closed_loop_run),
        "--out",
        str(tmp_path / "v.mp4"),
        env={"MUJOCO_GL": "osmesa"},
    )
    assert res.returncode == 2
    assert "libegl1" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.slow
def test_simulate_video_in_one_step(tmp_path):
    out, video = tmp_path / "r.npz", tmp_path / "r.mp4"
    assert (
        main(
            [
                "simulate",
                "--model",
                "mujoco",
                "--voltage",
                "0",
                "--duration",
                "3",
                "--out",
                str(out),
                "--video",
                str(video),
                "--size",
                "320x240",
                "--fps",
                "10",
            ]
        )
        == 0
    )
    frames = iio.imread(video, index=None)
    assert frames.shape == (30, 240, 320, 3)


@pytest.mark.parametrize(
    "case, message",
    [
        ("npy", "is a single array"),
        ("meta", "meta is not JSON"),
        ("nan", "x must hold finite numbers"),
        ("order", "t must increase strictly"),
        ("extra", "r_ref must be numbers with one row per sample"),
        ("strings", "x must hold finite numbers"),
        ("t_off", "t_ball_off must be one number"),
        ("complex", "x must hold finite numbers"),
        ("meta_list", "meta must be a JSON object"),
        ("extra_shape", "r_ref must have shape (5,)"),
    ],
)
def test_malformed_run_files_are_refused(tmp_path, case, message):
    t = np.arange(5) * 0.01
    arrays = {"t": t, "x": np.zeros((5, 4)), "u": np.zeros(5)}
    path = tmp_path / "run.npz"
    if case == "npy":
        path = tmp_path / "run.npy"
        np.save(path, np.zeros(3))
    else:
        if case == "meta":
            arrays["meta"] = np.array("{not json")
        elif case == "nan":
            arrays["x"][2, 1] = np.nan
        elif case == "order":
            arrays["t"] = t[::-1].copy()
        elif case == "extra":
            arrays["r_ref"] = np.zeros(3)
        elif case == "strings":
            arrays["x"] = np.full((5, 4), "a")
        elif case == "t_off":
            arrays["t_ball_off"] = np.zeros(2)
        elif case == "complex":
            arrays["x"] = np.zeros((5, 4), dtype=complex)
        elif case == "meta_list":
            arrays["meta"] = np.array("[1, 2]")
        elif case == "extra_shape":
            arrays["r_ref"] = np.zeros((5, 2))
        np.savez(path, **arrays)
    with pytest.raises(UserError, match=re.escape(message)):
        Run.load(path)


def _near(frame, colour, tol=40):
    return np.abs(frame.astype(int) - np.array(colour)).sum(axis=2) < tol


def test_the_strip_charts_last_point_is_r_at_that_frame(params, closed_loop_run):
    """On rendered frames, the chart's dot and trace end where the run's r is, within 1 px."""
    from bbmujoco.rendering.replay import Video
    from bbmujoco.rendering.run_chart import RUN_COLOURS
    from bbmujoco.rendering.strip_chart import DOT

    run = Run.load(closed_loop_run)
    with Replayer(params, 640, 360) as rep:
        video = Video(rep, [("", run)], fps=10)
        for k in (15, 45):  # climbing towards 0.8 m, and settled
            frame = video.frame(k)
            panel = video.chart.panels[0]
            top, left, height, width = panel.rect
            r = float(np.interp(video.times[k], run.t, run.x[:, 2]))
            expected = top + (panel.hi - r) / (panel.hi - panel.lo) * (height - 1)
            last = left + width - 1
            blue = _near(frame, RUN_COLOURS[0])
            dot_rows = np.flatnonzero(blue[:, last + DOT])  # right of the plot: the dot alone
            assert dot_rows.size == 2 * DOT + 1
            assert abs(dot_rows.mean() - expected) <= 1.0, (k, dot_rows, expected)
            trace_rows = np.flatnonzero(blue[top : top + height, last - DOT - 1]) + top
            assert trace_rows.size and abs(trace_rows - expected).min() <= 1.0 + 2 * DOT


def test_an_open_loop_run_shows_no_reference(params, tmp_path, closed_loop_run):
    from bbmujoco.rendering.replay import Video
    from bbmujoco.rendering.run_chart import REFERENCE_COLOUR, reference_of

    out = tmp_path / "open.npz"
    args = ["simulate", "--model", "ode", "--voltage", "0.6", "--duration", "1", "--out", str(out)]
    assert main(args) == 0
    open_loop, closed = Run.load(out), Run.load(closed_loop_run)
    assert "r_ref" in open_loop.extra and reference_of(open_loop) is None
    with Replayer(params, 640, 360) as rep:
        shown = {}
        for name, run in (("open", open_loop), ("closed", closed)):
            video = Video(rep, [("", run)], fps=10)
            labels = [text.split()[0] for _, text, _ in video.chart.legend(0.5)]
            shown[name] = (labels, _near(video.frame(5), REFERENCE_COLOUR, 60).sum())
    assert shown["open"][0] == ["r", "V"] and shown["closed"][0] == ["r_ref", "r", "V"]
    assert shown["open"][1] == 0 < shown["closed"][1]  # neither marker nor trace in open loop


@pytest.mark.slow
def test_a_comparison_video_shows_both_runs(params, tmp_path, closed_loop_run):
    from bbmujoco.rendering.replay import animate_runs

    run = Run.load(closed_loop_run)
    late = Run(t=run.t, x=run.x[::-1].copy(), u=run.u, extra=run.extra)
    video = tmp_path / "both.mp4"
    frames = animate_runs([("lqr", run), ("other", late)], video, params, fps=5, size=(640, 360))
    got = iio.imread(video, index=None)
    assert got.shape == (frames, 360, 640, 3) and frames == 30
    # two rigs stacked on the left: the halves differ where the balls are
    top, bottom = got[0, :180, :390].astype(int), got[0, 180:, :390].astype(int)
    assert np.abs(top - bottom).mean() > 0.5
