"""bbmujoco: the ball-and-beam optimal-control study on MuJoCo physics."""

import os

# Offscreen rendering on a headless machine: MuJoCo reads MUJOCO_GL when it is imported, so
# choose Mesa's EGL here, before any module imports mujoco, unless the user chose or a
# display exists.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

# One BLAS thread per process unless the user chose: every matrix here has a few dozen rows
# at most, so OpenBLAS's threads only contend, and with several processes at once (the
# study's workers, a parallel test run) they made a stack of small matrix exponentials 100x
# slower on a busy 2-core machine (docs/speed.md). OpenBLAS reads this when numpy loads it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

#: The package version, the one place it is written (pyproject.toml reads it from here).
__version__ = "0.1.0"
