"""Physical parameters of the ball and beam (the seed's ``bbsetup.m``) and derived constants.

One frozen :class:`BallBeamParams` feeds every model. Overrides come from a TOML file
whose keys are the field names (``[params]`` table or top level).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from bbmujoco.errors import UserError

MOTOR_INERTIA_MODELS = ("seed", "physical")


@dataclass(frozen=True)
class BallBeamParams:
    """Parameters of the ball, beam, lever, gear arm and DC motor, in SI units.

    Attributes
    ----------
    g : float
        Gravitational acceleration, m/s^2.
    ball_radius, ball_mass, ball_inertia : float
        Ball radius R (m), mass M (kg), rotational inertia J about its centre (kg m^2).
    beam_length, beam_mass, beam_inertia : float
        Beam length L (m), mass Mb (kg), inertia Jb about the pivot (kg m^2).
    lever_length, lever_mass, lever_inertia : float
        Lever length A (m), mass ML (kg), inertia JL about its end (kg m^2).
    gear_length, gear_mass, gear_inertia : float
        Gear arm length d (m), mass MG (kg), inertia JG about its hinge (kg m^2); the
        seed's JG carries an unexplained extra 0.002 kg m^2, kept (SPEC 4.2).
    gear_ratio : float
        Gearbox reduction G (motor turns per gear turn).
    gearbox_inertia, rotor_inertia : float
        Gearbox and motor-rotor inertia (kg m^2), both on the motor side.
    motor_inertia_model : str
        ``"seed"``: JM = gearbox + rotor * G (the seed's formula, reproduces its tables);
        ``"physical"``: JM = gearbox + rotor * G^2, reflected to the gear (SPEC 4.1).
    motor_torque_constant : float
        Motor torque constant on the motor shaft, N m/A.
    motor_speed_constant : float
        Motor speed constant, rpm/V.
    winding_resistance : float
        Winding resistance RM, ohm.
    gearbox_efficiency : float
        Gearbox torque efficiency eta, 0 < eta <= 1.
    rated_voltage : float
        Rated motor voltage, V: the controllers' limit.
    encoder_counts : int
        Encoder counts per gear turn (the seed's 512, SPEC 4.6: a quantum of 2 pi / 512 at
        the gear, though a motor-side encoder behind the gearbox would be G times finer).
    """

    g: float = 9.81
    ball_radius: float = 0.015
    ball_mass: float = 0.11
    ball_inertia: float = 9.99e-6
    beam_length: float = 1.0
    beam_mass: float = 0.301
    beam_inertia: float = 0.1
    lever_length: float = 0.2
    lever_mass: float = 0.060134
    lever_inertia: float = 8.01792e-4
    gear_length: float = 0.03
    gear_mass: float = 9.020156e-3
    gear_inertia: float = 2.70605e-6 + 0.002
    gear_ratio: float = 53.0
    gearbox_inertia: float = 0.4e-7
    rotor_inertia: float = 2.48e-7
    motor_inertia_model: str = "seed"
    motor_torque_constant: float = 3.21e-3
    motor_speed_constant: float = 2970.0
    winding_resistance: float = 0.883
    gearbox_efficiency: float = 0.60
    rated_voltage: float = 4.0
    encoder_counts: int = 512

    def __post_init__(self) -> None:
        validate(self)

    # --- derived constants -------------------------------------------------------------
    @property
    def motor_inertia(self) -> float:
        """Motor and gearbox inertia JM reflected to the gear, kg m^2."""
        exponent = 1 if self.motor_inertia_model == "seed" else 2
        return self.gearbox_inertia + self.rotor_inertia * self.gear_ratio**exponent

    @property
    def km(self) -> float:
        """Torque constant at the gear, km = k_M0 G, N m/A (before efficiency)."""
        return self.motor_torque_constant * self.gear_ratio

    @property
    def ke(self) -> float:
        """Back-emf constant at the gear, V s/rad."""
        return self.gear_ratio / self.motor_speed_constant * 60.0 / (2.0 * math.pi)

    @property
    def kv(self) -> float:
        """Voltage-to-torque gain at the gear, kv = eta km / RM, N m/V."""
        return self.gearbox_efficiency * self.km / self.winding_resistance

    @property
    def kb(self) -> float:
        """Back-emf damping at the gear, kb = kv ke, N m s/rad."""
        return self.kv * self.ke

    @property
    def gear_hinge(self) -> tuple[float, float]:
        """Gear hinge position (x, z) in the world, m: (L - d, -A)."""
        return (self.beam_length - self.gear_length, -self.lever_length)

    def replace(self, **changes: Any) -> BallBeamParams:
        """Return a copy with some fields changed (validated)."""
        unknown = sorted(set(changes) - set(field_names()))
        if unknown:
            raise UserError(
                f"unknown parameter {unknown[0]!r}; allowed: {', '.join(field_names())}"
            )
        return dataclasses.replace(self, **changes)


def field_names() -> list[str]:
    """Names of the parameters, in declaration order."""
    return [f.name for f in fields(BallBeamParams)]


_POSITIVE = (
    "g",
    "ball_radius",
    "ball_mass",
    "ball_inertia",
    "beam_length",
    "beam_mass",
    "beam_inertia",
    "lever_length",
    "lever_mass",
    "lever_inertia",
    "gear_length",
    "gear_mass",
    "gear_inertia",
    "gear_ratio",
    "rotor_inertia",
    "motor_torque_constant",
    "motor_speed_constant",
    "winding_resistance",
    "rated_voltage",
)


def validate(p: BallBeamParams) -> None:
    """Check a parameter set; raise :class:`UserError` naming the first bad value.

    Masses, lengths, inertias and motor constants must be finite and positive, the
    gearbox inertia non-negative, 0 < eta <= 1, and the four-bar must close over the
    whole gear turn with the ball's beam above the gear.
    """
    for name in field_names():
        value = getattr(p, name)
        if name == "motor_inertia_model":
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise UserError(f"parameter {name} must be a number, got {value!r}")
    if not (isinstance(p.encoder_counts, int) and p.encoder_counts >= 1):
        raise UserError(
            f"parameter encoder_counts must be an integer >= 1, got {p.encoder_counts!r}"
        )
    for name in _POSITIVE:
        value = getattr(p, name)
        if not math.isfinite(value) or value <= 0:
            raise UserError(f"parameter {name} must be a finite number > 0, got {value!r}")
    if not (math.isfinite(p.gearbox_inertia) and p.gearbox_inertia >= 0):
        raise UserError(f"parameter gearbox_inertia must be >= 0, got {p.gearbox_inertia!r}")
    if not (0 < p.gearbox_efficiency <= 1):
        raise UserError(
            f"parameter gearbox_efficiency must be in (0, 1], got {p.gearbox_efficiency!r}"
        )
    if p.motor_inertia_model not in MOTOR_INERTIA_MODELS:
        raise UserError(
            f"parameter motor_inertia_model must be one of {', '.join(MOTOR_INERTIA_MODELS)}, "
            f"got {p.motor_inertia_model!r}"
        )
    for body, inertia, mass, length in (
        ("beam", p.beam_inertia, p.beam_mass, p.beam_length),
        ("lever", p.lever_inertia, p.lever_mass, p.lever_length),
        ("gear", p.gear_inertia, p.gear_mass, p.gear_length),
    ):
        # centre of mass at mid-length: the inertia about the hinge must exceed m (l/2)^2
        if inertia <= mass * (length / 2) ** 2:
            raise UserError(
                f"parameter {body}_inertia must exceed {body}_mass * ({body}_length/2)^2 = "
                f"{mass * (length / 2) ** 2:.6g} kg m^2 (parallel-axis theorem), got {inertia}"
            )
    _check_fourbar_closes(p)


def _check_fourbar_closes(p: BallBeamParams) -> None:
    """The beam end (radius L about the pivot) must reach the lever (radius A about the gear tip).

    Freudenstein's loop closes for a gear angle when the pivot-to-gear-tip distance rho
    satisfies |L - A| < rho < L + A; it must hold for every gear angle, with a margin so that
    the linkage never reaches a toggle (singular) pose.
    """
    L, A, d = p.beam_length, p.lever_length, p.gear_length
    hx, hz = p.gear_hinge
    hinge_distance = math.hypot(hx, hz)
    rho_min, rho_max = abs(hinge_distance - d), hinge_distance + d
    if d >= hinge_distance or not (abs(L - A) < rho_min and rho_max < L + A):
        raise UserError(
            "the four-bar does not close over the whole gear turn: need "
            f"|L - A| < |pivot - gear tip| < L + A, got L={L}, A={A}, d={d} "
            f"(gear tip {rho_min:.4g}..{rho_max:.4g} m from the pivot); "
            "shorten the gear arm or change L, A"
        )


def load_params(path: str | Path | None = None, **overrides: Any) -> BallBeamParams:
    """Build parameters from the defaults, a TOML file and keyword overrides.

    Parameters
    ----------
    path : str or Path, optional
        TOML file; keys are :class:`BallBeamParams` field names, at top level or in a
        ``[params]`` table.
    **overrides
        Field values applied after the file.

    Raises
    ------
    UserError
        For a missing or malformed file, an unknown key or an invalid value.
    """
    values: dict[str, Any] = {}
    if path is not None:
        try:
            with open(path, "rb") as f:
                data = tomllib.load(f)
        except FileNotFoundError:
            raise UserError(f"parameter file {str(path)!r} does not exist") from None
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise UserError(f"parameter file {str(path)!r} cannot be read: {exc}") from None
        if isinstance(data.get("params"), dict):
            others = sorted(set(data) - {"params"})
            if others:
                raise UserError(
                    f"parameter file {str(path)!r} has {others[0]!r} beside its [params] table; "
                    "put every parameter in [params] or all at the top level"
                )
            data = data["params"]
        values.update(data)
    values.update(overrides)
    unknown = sorted(set(values) - set(field_names()))
    if unknown:
        raise UserError(
            f"unknown parameter {unknown[0]!r} in {str(path) if path else 'overrides'}; "
            f"allowed: {', '.join(field_names())}"
        )
    return BallBeamParams(**values)
