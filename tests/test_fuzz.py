"""Bad input, fuzzed: any parameter-file value and any numeric flag gives a result or one line.

Property-based (hypothesis): every example runs the command line in-process, so an escaping
exception fails the test with its traceback; a refusal must be exit 2 with exactly one line
on stderr and no output file.
"""

import contextlib
import json
import math

import pytest
from cli_runner import run_in_process
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from bbmujoco.machine.params import RANGES, field_names

FUZZ = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _cli(*argv: object) -> tuple[int, str, str]:
    res = run_in_process(*argv)
    return res.returncode, res.stdout, res.stderr


def _one_line_refusal(code: int, err: str) -> None:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bbmujoco: error: "), err
    assert "Traceback" not in err


# --- TOML values -----------------------------------------------------------------------------
def _toml_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12).map(
    lambda t: json.dumps(t, ensure_ascii=False)
)
_scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(_toml_float),
    st.integers(min_value=-(2**63), max_value=2**63 - 1).map(str),
    st.booleans().map(lambda b: "true" if b else "false"),
    _text,
    st.sampled_from(["1979-05-27", "07:32:00", "1979-05-27T07:32:00Z"]),
)
TOML_VALUES = st.one_of(
    _scalars,
    st.lists(_scalars, max_size=3).map(lambda v: "[" + ", ".join(v) + "]"),
    st.dictionaries(st.sampled_from("abc"), _scalars, max_size=2).map(
        lambda d: "{ " + ", ".join(f"{k} = {v}" for k, v in d.items()) + " }"
    ),
)
#: Values no parameter accepts: not finite, far out of every range, or not a number.
BAD_NUMBERS = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "-1", "0.0", "-0.0"]),
    st.floats(max_value=-1e-9, allow_nan=False).map(_toml_float),
    st.floats(min_value=1e7, allow_infinity=False).map(_toml_float),
    st.booleans().map(lambda b: "true" if b else "false"),
    _text,
    st.just("[1.0, 2.0]"),
    st.just("{ value = 1.0 }"),
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.slow  # over 2 s: the dev loop skips it
@FUZZ
@given(key=st.sampled_from(field_names()), value=TOML_VALUES)
def test_any_parameter_value_gives_a_trim_or_one_line(folder, key, value):
    path = folder / "p.toml"
    path.write_text(f"{key} = {value}\n")
    code, out, err = _cli("trim", "--model", "ode", "--r", "0.5", "--json", "--params", str(path))
    if code == 0:
        assert math.isfinite(json.loads(out)["u0"]) and err == ""
    else:
        _one_line_refusal(code, err)


@pytest.mark.slow  # over 2 s: the dev loop skips it
@FUZZ
@given(key=st.sampled_from(sorted(RANGES)), value=BAD_NUMBERS)
def test_bad_numbers_are_refused_with_exit_2(folder, key, value):
    with contextlib.suppress(ValueError):
        low, high = RANGES[key]
        assume(not low <= float(value) <= high)  # gearbox_inertia may be 0 or tiny
    path = folder / "p.toml"
    path.write_text(f"{key} = {value}\n")
    code, _, err = _cli("trim", "--model", "ode", "--r", "0.5", "--params", str(path))
    _one_line_refusal(code, err)
    assert key in err or "cannot be read" in err  # a string TOML itself refuses


@settings(max_examples=25, deadline=None)
@given(
    key=st.sampled_from(sorted(RANGES)),
    where=st.sampled_from([0.0, 1e-6, 0.5, 1 - 1e-6, 1.0]),
)
def test_the_mujoco_machine_builds_across_the_ranges(tmp_path_factory, key, where):
    """Any in-range value builds and trims on MuJoCo, or is refused in one line."""
    low, high = RANGES[key]
    value = low + where * (high - low)
    value = int(round(value)) if key == "encoder_counts" else value
    path = tmp_path_factory.mktemp("range") / "p.toml"
    path.write_text(f"{key} = {value!r}\n")
    code, out, err = _cli("trim", "--model", "mujoco", "--r", "0.5", "--json", "--params", path)
    if code == 0:
        assert math.isfinite(json.loads(out)["u0"])
    else:
        assert code in (1, 2) and len(err.strip().splitlines()) == 1, err


# --- numeric flags ---------------------------------------------------------------------------
ANY_TEXT = st.one_of(
    st.text(max_size=10),
    st.floats().map(repr),
    st.integers().map(str),
    st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "", " ", "0x10"]),
)
BAD_TEXT = st.one_of(
    st.text(st.characters(whitelist_categories=("L",)), min_size=1, max_size=6),
    st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "-1", "", "1,2"]),
)
CHEAP = ("simulate", "--model", "ode", "--duration", "0.05")


@pytest.mark.slow  # over 2 s: the dev loop skips it
@FUZZ
@given(
    flag=st.sampled_from(["--r0", "--noise", "--seed", "--saturation", "--r-lin", "--dt", "--ref"]),
    value=ANY_TEXT,
    controller=st.sampled_from(["open", "lqr"]),
)
def test_any_simulate_flag_value_gives_a_run_or_one_line(folder, flag, value, controller):
    out = folder / "run.npz"
    out.unlink(missing_ok=True)
    code, _, err = _cli(*CHEAP, "--controller", controller, f"{flag}={value}", "--out", str(out))
    if code == 0:
        assert out.is_file()
    else:
        _one_line_refusal(code, err)
        assert not out.exists()


@pytest.mark.slow  # over 2 s: the dev loop skips it
@FUZZ
@given(
    args=st.one_of(
        st.tuples(st.just("simulate"), st.just("--duration"), BAD_TEXT),
        st.tuples(st.just("simulate"), st.just("--fps"), BAD_TEXT),
        st.tuples(st.just("simulate"), st.just("--size"), BAD_TEXT),
        st.tuples(st.just("covariance"), st.just("--runs"), BAD_TEXT),
        st.tuples(st.just("covariance"), st.just("--wave"), BAD_TEXT),
        st.tuples(st.just("covariance"), st.just("--threads"), BAD_TEXT),
        st.tuples(st.just("covariance"), st.just("--noise"), BAD_TEXT),
        st.tuples(st.just("covariance"), st.just("--duration"), BAD_TEXT),
        st.tuples(st.just("covariance"), st.just("--settle"), BAD_TEXT),
        st.tuples(st.sampled_from(["trim", "linearize", "design"]), st.just("--r"), BAD_TEXT),
        st.tuples(st.just("design"), st.just("--rho"), BAD_TEXT),
        st.tuples(st.just("design"), st.just("--q"), BAD_TEXT),
    )
)
def test_bad_flag_values_are_refused_before_any_work(folder, args):
    command, flag, value = args
    out = folder / "refused.npz"
    extra = {
        "simulate": ["--model", "ode", "--out", str(out), "--video", str(folder / "v.mp4")],
        "covariance": ["--model", "ode", "--runs", "4", "--duration", "6"],
    }.get(command, ["--model", "ode"])
    code, _, err = _cli(command, *extra, f"{flag}={value}")
    _one_line_refusal(code, err)
    assert not out.exists()
