"""Offscreen rendering: replay any run (MuJoCo, analytic or linear) through the MJCF scene.

A video is a rendering of a :class:`~bbmujoco.simulation.run.Run`, not a new simulation: each frame
sets the linkage from theta by the exact kinematics and the ball from r (a ball off the beam
falls ballistically from where it left, onto the floor), lays the reference marker on the
beam at r_ref (none for an open-loop run), renders with MuJoCo's offscreen OpenGL
(``MUJOCO_GL=egl`` when headless) and draws a strip chart of r, r_ref and V over the last
seconds with their current values (:mod:`bbmujoco.rendering.run_chart`). :func:`animate`
writes one run, :func:`animate_runs` several side by side (a comparison), as H.264 yuv420p
MP4.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from bbmujoco.errors import EGL_HINT, RenderUnavailable, UserError
from bbmujoco.files import atomic_file
from bbmujoco.machine import kinematics as kin
from bbmujoco.machine.model import load_model
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.machine.state import StateMap
from bbmujoco.rendering.run_chart import chart_of, reference_of
from bbmujoco.rendering.strip_chart import Rect, StripChart
from bbmujoco.simulation.run import Run

MAX_FPS = 240.0  # frames per second


def _check_frame(fps: float, width: int, height: int) -> None:
    """Frame rate in [1, 240] fps; width and height even (H.264 yuv420p), at least 16 pixels."""
    if not (math.isfinite(fps) and 1 <= fps <= MAX_FPS):
        raise UserError(f"the frame rate must be in [1, {MAX_FPS:g}] fps, got {fps}")
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise UserError(
            f"the frame size needs even width and height of at least 16 pixels, "
            f"got {width}x{height}"
        )


def _check_scene(m: mujoco.MjModel, width: int, height: int, camera: str) -> None:
    cameras = [m.camera(i).name for i in range(m.ncam)]
    if camera not in cameras:
        raise UserError(f"unknown camera {camera!r}; the scene has {', '.join(cameras)}")
    if width > m.vis.global_.offwidth or height > m.vis.global_.offheight:
        raise UserError(
            f"frame size {width}x{height} exceeds the offscreen buffer "
            f"{m.vis.global_.offwidth}x{m.vis.global_.offheight}"
        )


def check_video_options(p: BallBeamParams, fps: float, size: tuple[int, int], camera: str) -> None:
    """Refuse bad video options before any work (no OpenGL needed): fps, size, camera."""
    _check_frame(fps, *size)
    _check_scene(load_model(p, scene=True, motor="native"), *size, camera)


def check_opengl(p: BallBeamParams) -> None:
    """Open and close a tiny renderer: raise :class:`RenderUnavailable` now, not after work."""
    with Replayer(p, 64, 64):
        pass


#: Font of the overlay and the chart's legend: MuJoCo's 150 % scale from this frame width up.
LARGE_FONT_WIDTH = 1000  # px
#: Share of the frame's width the rigs take in a comparison (the chart takes the rest).
COMPARISON_VIEWS = 0.62
#: The chart of a single run: its box's width and height as shares of the frame's.
CHART_SHARE = (0.34, 0.36)

#: A pose to draw: gear angle theta (rad), ball centre (x, z) (m), reference r_ref (m, NaN: none).
Pose = tuple[float, NDArray[np.float64], float]


class Replayer:
    """Renders frames of the machine in ``mjcf/scene.xml`` at given states.

    Parameters
    ----------
    p : BallBeamParams
        Parameters (the geometry to draw).
    width, height : int
        Frame size in pixels (at most the scene's offscreen buffer).
    camera : str
        A camera of the scene: ``front``, ``close`` or ``perspective``.
    drawn : bool
        Draw the rig's drawn-only geoms (stand, motor, channel, sensor, ...); without them,
        the machine as it was drawn before (the bench compares the two).
    """

    def __init__(
        self,
        p: BallBeamParams,
        width: int = 640,
        height: int = 480,
        camera: str = "front",
        *,
        drawn: bool = True,
    ) -> None:
        self.p = p
        self.model = load_model(p, scene=True, motor="native", drawn=drawn)
        m = self.model
        _check_scene(m, width, height, camera)
        m.vis.quality.offsamples = 0
        self.data = mujoco.MjData(m)
        self.map = StateMap(m, p)
        self.width, self.height = width, height
        scale = mujoco.mjtFontScale.mjFONTSCALE_150
        if width < LARGE_FONT_WIDTH:
            scale = mujoco.mjtFontScale.mjFONTSCALE_100
        try:
            self._gl = mujoco.GLContext(width, height)
            self._gl.make_current()
            self._con = mujoco.MjrContext(m, scale)
        except Exception as exc:  # noqa: BLE001 - any GL failure means: no usable OpenGL
            backend = os.environ.get("MUJOCO_GL", "default")
            raise RenderUnavailable(
                f"no usable OpenGL for offscreen rendering (MUJOCO_GL={backend}: {exc}); {EGL_HINT}"
            ) from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._scene = mujoco.MjvScene(m, maxgeom=500)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = m.camera(camera).id
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._marker = m.body("reference_marker").mocapid[0]
        self._floor = float(m.geom("floor").pos[2])
        #: height of one line of the overlay's font, pixels
        self.line_height = int(self._con.charHeight) + 6

    def __enter__(self) -> Replayer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Free the OpenGL context."""
        if getattr(self, "_gl", None) is not None:
            self._con.free()
            self._gl.free()
            self._gl = None

    def set_pose(self, theta: float, ball: NDArray[np.float64], r_ref: float) -> None:
        """Pose the linkage at gear angle ``theta``, the ball centre at ``ball`` (x, z).

        The reference marker lies on the beam at ``r_ref`` (hidden when it is NaN).
        """
        d, i = self.data, self.map.idx
        self.map.set_linkage(d, theta, 0.0)
        d.qpos[i.ball_x], d.qpos[i.ball_z] = ball
        alpha = float(d.qpos[i.beam])  # the beam hinge reads alpha, about -y
        if math.isfinite(r_ref):
            d.mocap_pos[self._marker] = [r_ref * math.cos(alpha), 0.0, r_ref * math.sin(alpha)]
        else:
            d.mocap_pos[self._marker] = [-10.0, 0.0, 0.0]
        d.mocap_quat[self._marker] = [math.cos(alpha / 2), 0.0, -math.sin(alpha / 2), 0.0]
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)

    def frame(
        self, theta: float, r: float, r_ref: float = math.nan, text: tuple[str, str] | None = None
    ) -> NDArray[np.uint8]:
        """Render the machine with the ball on the beam at ``r``; returns (H, W, 3) RGB."""
        alpha = float(kin.exact(self.p, theta).alpha)
        return self.render(theta, r * np.array([math.cos(alpha), math.sin(alpha)]), r_ref, text)

    def render(
        self,
        theta: float,
        ball: NDArray[np.float64],
        r_ref: float,
        text: tuple[str, str] | None = None,
    ) -> NDArray[np.uint8]:
        """Render one frame (RGB, top row first) with an optional two-column overlay."""
        return self.compose([(theta, ball, r_ref)], [text])

    def view_rects(self, count: int) -> list[Rect]:
        """Where ``count`` rigs are drawn, pixels: the whole frame for one, else stacked."""
        if count == 1:
            return [(0, 0, self.height, self.width)]
        width = round(COMPARISON_VIEWS * self.width)
        bands = np.linspace(0, self.height, count + 1).round().astype(int)
        return [(int(a), 0, int(b - a), width) for a, b in zip(bands, bands[1:], strict=False)]

    def chart_box(self, count: int) -> Rect:
        """The strip chart's box for ``count`` rigs, pixels: top right, or the right column."""
        margin = round(0.015 * self.width)
        if count == 1:
            w, h = round(CHART_SHARE[0] * self.width), round(CHART_SHARE[1] * self.height)
            return (margin, self.width - w - margin, h, w)
        left = round(COMPARISON_VIEWS * self.width) + margin
        return (margin, left, self.height - 2 * margin, self.width - left - margin)

    def _gl_rect(self, rect: Rect) -> mujoco.MjrRect:
        top, left, height, width = rect
        return mujoco.MjrRect(left, self.height - top - height, width, height)

    def compose(
        self,
        poses: Sequence[Pose],
        captions: Sequence[tuple[str, str] | None],
        chart: StripChart | None = None,
        now: float = 0.0,
    ) -> NDArray[np.uint8]:
        """One frame of ``poses`` (one rig each, :meth:`view_rects`), RGB with the top row first.

        Each rig gets its caption (two overlay columns, or None) at its top left; the strip
        chart, if any, is drawn at time ``now`` (s).
        """
        self._gl.make_current()
        scn, con = self._scene, self._con
        for rect, pose, caption in zip(self.view_rects(len(poses)), poses, captions, strict=True):
            self.set_pose(*pose)
            mujoco.mjv_updateScene(
                self.model,
                self.data,
                self._option,
                None,
                self._camera,
                mujoco.mjtCatBit.mjCAT_ALL,
                scn,
            )
            scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            viewport = self._gl_rect(rect)
            mujoco.mjr_render(viewport, scn, con)
            if caption is not None:
                mujoco.mjr_overlay(
                    mujoco.mjtFont.mjFONT_NORMAL,
                    mujoco.mjtGridPos.mjGRID_TOPLEFT,
                    viewport,
                    caption[0],
                    caption[1],
                    con,
                )
        if chart is not None:
            mujoco.mjr_rectangle(self._gl_rect(chart.box()), 0.09, 0.09, 0.11, 0.82)
            for rect, text, colour in chart.legend(now):
                rt, gt, bt = (c / 255 for c in colour)
                font = mujoco.mjtFont.mjFONT_NORMAL
                mujoco.mjr_label(self._gl_rect(rect), font, text, 0, 0, 0, 0, rt, gt, bt, con)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, con)
        frame = self._rgb[::-1].copy()
        if chart is not None:
            chart.draw(frame, now)
        return frame

    def ball_positions(self, run: Run, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ball centre (x, z) at ``times``: on the beam from r; off it, a ballistic fall."""
        x = _interp(run, times)
        alpha = kin.exact(self.p, x[:, 0]).alpha
        on = np.stack([x[:, 2] * np.cos(alpha), x[:, 2] * np.sin(alpha)], axis=-1)
        if not math.isfinite(run.t_ball_off):
            return on
        x_off = _interp(run, np.array([run.t_ball_off]))[0]
        lk = kin.exact(self.p, x_off[0])
        et = np.array([math.cos(lk.alpha), math.sin(lk.alpha)])
        en = np.array([-math.sin(lk.alpha), math.cos(lk.alpha)])
        c0 = x_off[2] * et
        v0 = x_off[3] * et + x_off[2] * lk.dalpha * x_off[1] * en
        tau = np.clip(times - run.t_ball_off, 0.0, None)[:, None]
        fall = c0 + v0 * tau + 0.5 * np.array([0.0, -self.p.g]) * tau**2
        ground = self._floor + self.p.ball_radius
        landed = fall[:, 1] < ground
        if landed.any():
            first = int(np.argmax(landed))
            fall[landed] = [fall[first, 0], ground]
        return np.where((times >= run.t_ball_off)[:, None], fall, on)


def _interp(run: Run, times: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.stack([np.interp(times, run.t, run.x[:, j]) for j in range(4)], axis=-1)


#: The most frames one video may have (about 9 hours at 30 fps).
MAX_FRAMES = 1_000_000


def frame_times(run: Run, fps: float) -> NDArray[np.float64]:
    """Frame times of a video of ``run`` at ``fps``: duration x fps frames.

    Raises
    ------
    UserError
        If the video would have more than :data:`MAX_FRAMES` frames.
    """
    duration = float(run.t[-1] - run.t[0])
    frames = max(round(duration * fps), 1)
    if frames > MAX_FRAMES:
        raise UserError(
            f"a video of the {duration:g} s run at {fps:g} fps would have {frames} frames, "
            f"more than {MAX_FRAMES}: replay a shorter run or at a lower frame rate"
        )
    return run.t[0] + np.arange(frames) / fps


def animate(
    run: Run,
    out: str | Path,
    p: BallBeamParams,
    *,
    fps: float = 30.0,
    size: tuple[int, int] = (1280, 720),
    camera: str = "front",
    progress: Callable[[float], None] | None = None,
) -> int:
    """Render ``run`` to an H.264 yuv420p MP4 at ``out`` (written atomically); return frames."""
    return animate_runs([("", run)], out, p, fps=fps, size=size, camera=camera, progress=progress)


def animate_runs(
    runs: Sequence[tuple[str, Run]],
    out: str | Path,
    p: BallBeamParams,
    *,
    fps: float = 30.0,
    size: tuple[int, int] = (1280, 720),
    camera: str = "front",
    progress: Callable[[float], None] | None = None,
) -> int:
    """Render labelled ``runs`` into one H.264 yuv420p MP4 at ``out``; return the frames.

    One run fills the frame; several stand one above the other, each labelled, beside a
    strip chart of all of them. The frames follow the first run's duration (written
    atomically: all of the video or nothing).
    """
    import imageio.v2 as imageio

    width, height = size
    _check_frame(fps, width, height)  # the scene is checked by the Replayer
    with Replayer(p, width, height, camera) as rep:
        video = Video(rep, runs, fps)
        with atomic_file(Path(out)) as tmp:
            writer = imageio.get_writer(
                tmp,
                format="FFMPEG",
                fps=fps,
                codec="libx264",
                pixelformat="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
            )
            with writer:
                for k in range(video.times.size):
                    writer.append_data(video.frame(k))
                    if progress is not None:
                        progress((k + 1) / video.times.size)
    return int(video.times.size)


class Video:
    """The frames of a video of labelled ``runs`` at ``fps``, rendered by ``rep``.

    Attributes
    ----------
    times : ndarray
        Frame times, s (the first run's, :func:`frame_times`).
    chart : StripChart
        The strip chart drawn into every frame.
    """

    def __init__(self, rep: Replayer, runs: Sequence[tuple[str, Run]], fps: float) -> None:
        if not runs:
            raise UserError("a video needs at least one run")
        self._rep, self._labels = rep, [label for label, _ in runs]
        self.times = frame_times(runs[0][1], fps)
        self._states = [_interp(run, self.times) for _, run in runs]
        self._refs = []
        for _, run in runs:
            ref = reference_of(run)
            nan = np.full(self.times.size, math.nan)
            self._refs.append(nan if ref is None else np.interp(self.times, run.t, ref))
        self._balls = [rep.ball_positions(run, self.times) for _, run in runs]
        self.chart = chart_of(runs, rep.p, rep.chart_box(len(runs)), rep.line_height)

    def frame(self, k: int) -> NDArray[np.uint8]:
        """Frame ``k`` (RGB, top row first): every rig, its caption and the strip chart."""
        t = float(self.times[k])
        poses = [
            (float(x[k, 0]), ball[k], float(ref[k]))
            for x, ball, ref in zip(self._states, self._balls, self._refs, strict=True)
        ]
        captions = [(label or "t", f"{t:6.2f} s") for label in self._labels]
        return self._rep.compose(poses, captions, self.chart, t)
