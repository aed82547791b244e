"""A simulated run: its time series and metadata, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bbmujoco.errors import UserError


@dataclass
class Run:
    """Time series of one simulation, in the SPEC's state order and SI units.

    Attributes
    ----------
    t : ndarray (N,)
        Sample times, s.
    x : ndarray (N, 4)
        States ``[theta, theta_dot, r, r_dot]``: rad, rad/s, m, m/s.
    u : ndarray (N,)
        Applied motor voltage over the interval that starts at each sample, V.
    t_ball_off : float
        First time the ball left the beam (r < 0 or r > L), s; NaN if it stayed on.
    extra : dict of str to ndarray
        Further series (``r_ref``, ``y``, ``x_hat``, ...), each with N rows.
    meta : dict
        What produced the run (model, parameters, command), JSON-serializable.
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    u: NDArray[np.float64]
    t_ball_off: float = float("nan")
    extra: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def save(self, path: str | Path) -> Path:
        """Write the run to ``path`` (``.npz``) atomically: all of it or nothing."""
        path = Path(path)
        arrays = {"t": self.t, "x": self.x, "u": self.u, "t_ball_off": np.float64(self.t_ball_off)}
        arrays.update(self.extra)
        arrays["meta"] = np.array(json.dumps(self.meta, sort_keys=True))
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | Path) -> Run:
        """Read a run written by :meth:`save`; raise :class:`UserError` if it is not one."""
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise UserError(f"run file {str(path)!r} does not exist") from None
        except (OSError, ValueError) as exc:
            raise UserError(f"run file {str(path)!r} is not a readable .npz: {exc}") from None
        missing = [k for k in ("t", "x", "u") if k not in data]
        if missing:
            raise UserError(f"run file {str(path)!r} lacks {missing[0]!r}; it needs t, x and u")
        t, x, u = data.pop("t"), data.pop("x"), data.pop("u")
        if t.ndim != 1 or x.shape != (t.size, 4) or u.shape != t.shape or t.size < 2:
            raise UserError(
                f"run file {str(path)!r} has t {t.shape}, x {x.shape}, u {u.shape}; "
                "need t (N,), x (N, 4), u (N,) with N >= 2"
            )
        t_off = float(data.pop("t_ball_off", np.nan))
        meta = json.loads(str(data.pop("meta"))) if "meta" in data else {}
        return cls(t=t, x=x, u=u, t_ball_off=t_off, extra=data, meta=meta)
