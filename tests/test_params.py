import math

import pytest

from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams, load_params


def test_derived_motor_constants_match_spec(params):
    # docs/machine.md: kv ~ 0.11560 N m/V, kb ~ 0.019699 N m s/rad
    assert params.kv == pytest.approx(0.11560, rel=1e-4)
    assert params.kb == pytest.approx(0.019699, rel=1e-4)
    assert params.ke == pytest.approx(53 / 2970 * 60 / (2 * math.pi), rel=1e-12)
    assert params.motor_inertia == pytest.approx(0.4e-7 + 2.48e-7 * 53, rel=1e-12)


def test_physical_motor_inertia_reflects_by_g_squared():
    p = BallBeamParams(motor_inertia_model="physical")
    assert p.motor_inertia == pytest.approx(0.4e-7 + 2.48e-7 * 53**2, rel=1e-12)
    assert p.motor_inertia > 50 * BallBeamParams().motor_inertia


def test_toml_overrides(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('ball_mass = 0.2\nmotor_inertia_model = "physical"\n')
    p = load_params(f)
    assert p.ball_mass == 0.2 and p.motor_inertia_model == "physical"
    g = tmp_path / "q.toml"
    g.write_text("[params]\nbeam_length = 1.1\n")
    assert load_params(g).beam_length == 1.1


@pytest.mark.parametrize(
    "text, match",
    [
        ("ball_mass = -1\n", r"ball_mass must be in \[0.0001, 100\], got -1"),
        ("beam_length = 1e308\n", r"beam_length must be in \[0.05, 10\], got 1e\+308"),
        ("ball_inertia = 1e-3\n", r"ball_inertia must be at most that of a hollow ball"),
        ("ball_mas = 1\n", r"unknown parameter 'ball_mas'"),
        ("gearbox_efficiency = 1.5\n", r"gearbox_efficiency must be in \[0.001, 1\]"),
        ("gearbox_efficiency = 0\n", r"gearbox_efficiency must be in \[0.001, 1\]"),
        ("lever_inertia = 0\n", r"lever_inertia must be in \[1e-10, 1000\]"),
        ('beam_length = "long"\n', r"beam_length must be a number"),
        ('motor_inertia_model = "g3"\n', r"motor_inertia_model must be one of published, physical"),
        ("gear_length = 0.15\n", r"four-bar does not close over the whole gear turn"),
        ("ball_mass = [\n", r"cannot be read"),
        ("beam_length = 1.5\n", r"beam_inertia must exceed beam_mass"),
    ],
)
def test_bad_parameter_files_are_named(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(UserError, match=match):
        load_params(f)


def test_missing_file(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        load_params(tmp_path / "nope.toml")


def test_params_are_frozen(params):
    with pytest.raises(AttributeError):
        params.ball_mass = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "text, match",
    [
        ('gearbox_efficiency = "0.5"\n', "gearbox_efficiency must be a number"),
        ('gearbox_inertia = "x"\n', "gearbox_inertia must be a number"),
        ("gearbox_inertia = true\n", "gearbox_inertia must be a number"),
        ("encoder_counts = 0\n", r"encoder_counts must be in \[1, 1.67772e\+07\]"),
        ("encoder_counts = 1.5\n", "encoder_counts must be an integer"),
        ("ball_mass = 0.2\n[params]\nbeam_mass = 0.3\n", "beside its \\[params\\] table"),
    ],
)
def test_every_parameter_is_type_checked(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(UserError, match=match):
        load_params(f)


def test_encoder_counts_set_the_encoder_quantum(tmp_path):
    from bbmujoco.simulation.sensors import SensorConfig

    f = tmp_path / "fine.toml"
    f.write_text("encoder_counts = 27136\n")  # 512 counts on the motor, behind the 53:1 box
    q = SensorConfig.for_params(load_params(f)).encoder_quantum
    assert q == pytest.approx(2 * math.pi / 27136)
