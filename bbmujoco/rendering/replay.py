"""Offscreen rendering: replay any run (MuJoCo, analytic or linear) through the MJCF scene.

A video is a rendering of a :class:`~bbmujoco.simulation.run.Run`, not a new simulation: each frame
sets the linkage from theta by the exact kinematics and the ball from r (a ball off the beam
falls ballistically from where it left, onto the floor), moves the reference marker to
r_ref, renders with MuJoCo's offscreen OpenGL (``MUJOCO_GL=egl`` when headless) and writes
an overlay of t, r, r_ref and V. :func:`animate` writes H.264 yuv420p MP4.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from bbmujoco.errors import EGL_HINT, RenderUnavailable, UserError
from bbmujoco.files import atomic_file
from bbmujoco.machine import kinematics as kin
from bbmujoco.machine.model import BEAM_HALF_THICKNESS, load_model
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.machine.state import StateMap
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
    """

    def __init__(
        self, p: BallBeamParams, width: int = 640, height: int = 480, camera: str = "front"
    ) -> None:
        self.p = p
        self.model = load_model(p, scene=True, motor="native")
        m = self.model
        _check_scene(m, width, height, camera)
        m.vis.quality.offsamples = 0
        self.data = mujoco.MjData(m)
        self.map = StateMap(m, p)
        self.width, self.height = width, height
        try:
            self._gl = mujoco.GLContext(width, height)
            self._gl.make_current()
            self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150)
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
        """Pose the linkage at gear angle ``theta``, the ball centre at ``ball`` (x, z)."""
        d, i = self.data, self.map.idx
        self.map.set_linkage(d, theta, 0.0)
        d.qpos[i.ball_x], d.qpos[i.ball_z] = ball
        marker_z = -(self.p.ball_radius + 2 * BEAM_HALF_THICKNESS) - 0.012
        d.mocap_pos[self._marker] = [r_ref if math.isfinite(r_ref) else -10.0, 0.0, marker_z]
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
        self.set_pose(theta, ball, r_ref)
        self._gl.make_current()
        scn = self._scene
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
        mujoco.mjr_render(self._rect, scn, self._con)
        if text is not None:
            mujoco.mjr_overlay(
                mujoco.mjtFont.mjFONT_NORMAL,
                mujoco.mjtGridPos.mjGRID_TOPLEFT,
                self._rect,
                text[0],
                text[1],
                self._con,
            )
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._con)
        return self._rgb[::-1].copy()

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
    import imageio.v2 as imageio

    width, height = size
    _check_frame(fps, width, height)  # the scene is checked by the Replayer
    out = Path(out)
    times = frame_times(run, fps)
    x = _interp(run, times)
    r_ref = np.interp(times, run.t, run.extra["r_ref"]) if "r_ref" in run.extra else None
    volts = np.interp(times, run.t, run.u)
    with Replayer(p, width, height, camera) as rep:
        balls = rep.ball_positions(run, times)
        with atomic_file(out) as tmp:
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
                for k, t in enumerate(times):
                    ref = float(r_ref[k]) if r_ref is not None else math.nan
                    ref_text = f"{ref:.3f} m" if math.isfinite(ref) else "-"
                    text = (
                        "t\nr\nr_ref\nV",
                        f"{t:6.2f} s\n{x[k, 2]:.3f} m\n{ref_text}\n{volts[k]:+.2f} V",
                    )
                    writer.append_data(rep.render(float(x[k, 0]), balls[k], ref, text))
                    if progress is not None:
                        progress((k + 1) / len(times))
    return len(times)
