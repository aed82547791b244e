"""A simulated run: its time series and metadata, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bbmujoco.errors import RunFileError
from bbmujoco.files import atomic_file

#: Shapes of the known extra series after their N rows.
EXTRA_COLUMNS = {"r_ref": (), "w": (), "mu": (), "y": (2,), "x_hat": (4,)}


def _number(value: float | None) -> float:
    """A metadata number as a float (None, JSON's "not measured", is NaN)."""
    return math.nan if value is None else float(value)


@dataclass
class Run:
    """Time series of one simulation, in the state order [theta, theta_dot, r, r_dot] and SI units.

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
        if "mu_required" in self.meta:  # also a number of its own, beside the series
            arrays["mu_required"] = np.float64(_number(self.meta["mu_required"]))
        arrays["meta"] = np.array(json.dumps(self.meta, sort_keys=True))
        with atomic_file(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Run:
        """Read a run written by :meth:`save`; raise :class:`RunFileError` if it is not one."""
        name = repr(str(path))
        try:
            loaded = np.load(path, allow_pickle=False)
        except FileNotFoundError:
            raise RunFileError(f"run file {name} does not exist") from None
        except Exception as exc:  # noqa: BLE001 - whatever numpy says, it is not a run
            raise RunFileError(f"run file {name} is not a readable .npz: {exc}") from None
        if not hasattr(loaded, "files"):
            raise RunFileError(f"run file {name} is a single array, not a .npz run")
        with loaded as z:
            try:
                data = {k: z[k] for k in z.files}
            except Exception as exc:  # noqa: BLE001
                raise RunFileError(f"run file {name} is not a readable .npz: {exc}") from None
        missing = [k for k in ("t", "x", "u") if k not in data]
        if missing:
            raise RunFileError(f"run file {name} lacks {missing[0]!r}; it needs t, x and u")
        t, x, u = data.pop("t"), data.pop("x"), data.pop("u")
        if t.ndim != 1 or x.shape != (t.size, 4) or u.shape != t.shape or t.size < 2:
            raise RunFileError(
                f"run file {name} has t {t.shape}, x {x.shape}, u {u.shape}; "
                "need t (N,), x (N, 4), u (N,) with N >= 2"
            )
        for key, arr in (("t", t), ("x", x), ("u", u)):
            if arr.dtype.kind not in "iuf" or not np.all(np.isfinite(arr)):
                raise RunFileError(f"run file {name}: {key} must hold finite numbers")
        if not np.all(np.diff(t) > 0):
            raise RunFileError(f"run file {name}: t must increase strictly")
        for key in ("t_ball_off", "mu_required"):
            one = data.get(key, np.array(np.nan))
            if one.size != 1 or one.dtype.kind not in "iuf":
                raise RunFileError(f"run file {name}: {key} must be one number")
        t_off = data.pop("t_ball_off", np.array(np.nan))
        data.pop("mu_required", None)  # meta holds it too
        try:
            meta = json.loads(str(data.pop("meta"))) if "meta" in data else {}
        except (json.JSONDecodeError, RecursionError):  # nested too deep for the parser
            raise RunFileError(f"run file {name}: meta is not JSON") from None
        if not isinstance(meta, dict):
            raise RunFileError(f"run file {name}: meta must be a JSON object")
        for key, arr in data.items():
            shape = (t.size, *EXTRA_COLUMNS[key]) if key in EXTRA_COLUMNS else None
            if arr.dtype.kind not in "iuf" or arr.ndim == 0 or arr.shape[0] != t.size:
                raise RunFileError(
                    f"run file {name}: {key} must be numbers with one row per sample"
                )
            if shape is not None and arr.shape != shape:
                raise RunFileError(
                    f"run file {name}: {key} must have shape {shape}, got {arr.shape}"
                )
        return cls(
            t=t.astype(float),
            x=x.astype(float),
            u=u.astype(float),
            t_ball_off=float(t_off.reshape(())),
            extra=data,
            meta=meta,
        )
