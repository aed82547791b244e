"""Command line entry: ``bbmujoco <command> ...`` (also ``python -m bbmujoco``).

MuJoCo reads ``MUJOCO_GL`` when it is imported, and with an unusable OpenGL backend the
import itself fails; this entry imports it first, so that such a machine gets one line
naming the backend and the package that brings EGL instead of a traceback.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from bbmujoco.errors import EGL_HINT


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: check that MuJoCo imports, then run the command."""
    import bbmujoco  # noqa: F401 - chooses MUJOCO_GL=egl on a headless machine

    try:
        import mujoco  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any failure here is the OpenGL backend's
        backend = os.environ.get("MUJOCO_GL", "default")
        print(
            f"bbmujoco: error: MuJoCo cannot load its OpenGL backend MUJOCO_GL={backend} "
            f"({type(exc).__name__}: {exc}); use MUJOCO_GL=egl and {EGL_HINT}",
            file=sys.stderr,
        )
        return 2
    from bbmujoco.cli.app import run

    return run(argv)


if __name__ == "__main__":
    sys.exit(main())
