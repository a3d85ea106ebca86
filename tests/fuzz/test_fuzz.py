"""Fuzzing the CLI and its parsers (issue 14): generated CSVs, motors and bounds files, damaged MCAP
files, random option values.

The property, for every input: exit 0 with a valid output, or exit 2 with one line and no output
(:mod:`tests.fuzz.harness`). The default run tries a few dozen derandomised inputs (a few seconds);
``-m slow`` runs the same properties on many more random ones. Failing inputs found are kept in
``tests/fuzz/corpus/`` and replayed by ``test_hostile.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests.fuzz.harness import check_cli, check_library, fresh

# the default run: few derandomised inputs, no shrinking (a failure there is replayed under -m slow
# or from the corpus), so its time stays bounded (~1 s per target on two cores)
QUICK = settings(max_examples=10, deadline=None, derandomize=True, database=None,
                 phases=(Phase.explicit, Phase.generate),
                 suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
LONG = settings(max_examples=300, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

JOINTS = ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")  # ever6's identified joints

# numbers a hostile file holds: ordinary, huge, tiny, signed zero, non-finite, and non-numbers
WEIRD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 1.0, 100.0]),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.text(max_size=6), st.none(), st.booleans(),
)


# --- CSV logs -------------------------------------------------------------------------------------------


@st.composite
def csv_logs(draw) -> tuple[str, list[str]]:
    """A CSV log: mostly well-formed (so the importer gets far), with damage drawn on top."""
    n = draw(st.one_of(st.integers(min_value=20, max_value=60), st.integers(min_value=0, max_value=5)))
    joints = list(JOINTS) if draw(st.booleans()) else draw(
        st.lists(st.sampled_from(JOINTS + ("x_joint9",)), min_size=0, max_size=7, unique=True))
    header = ["t"] + [f"{j}.q" for j in joints] + [f"{j}.i" for j in joints]
    step = draw(st.sampled_from([0.01, 0.01, 0.01, 0.001, 0.0, -0.01, 1.0]))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    rows = [[f"{k * step:.6g}"] + [f"{v:.6g}" for v in rng.uniform(-2, 2, 2 * len(joints))] for k in range(n)]
    for _ in range(draw(st.sampled_from([0, 0, 0, 1, 2, 3]))):  # damage: a cell replaced, a row cut, a row added
        if rows and draw(st.booleans()):
            r = draw(st.integers(0, len(rows) - 1))
            c = draw(st.integers(0, len(rows[r]) - 1)) if rows[r] else 0
            if rows[r]:
                rows[r][c] = str(draw(WEIRD))
        elif rows:
            r = draw(st.integers(0, len(rows) - 1))
            rows[r] = rows[r][: draw(st.integers(0, len(rows[r])))]
        else:
            rows.append([str(draw(WEIRD))])
    delimiter = draw(st.sampled_from([",", ",", ",", ";", "\t"]))
    text = "\n".join(delimiter.join(r) for r in [header, *rows])
    if draw(st.booleans()):
        text += "\n"
    flags = draw(st.lists(st.sampled_from([["--current-unit", "mA"], ["--angle-unit", "deg"], ["--rate", "100"],
                                           ["--max-gap", "0"], ["--interp", "linear"], ["--drop-nonfinite"],
                                           ["--time-unit", "ms"], ["--rate", "-1"], ["--delimiter", ";"]]),
                          max_size=3))
    return text, [f for pair in flags for f in pair]


def _csv_property(tmp_path: Path, log: tuple[str, list[str]]) -> None:
    from sysid.dataset import read_dataset

    folder = fresh(tmp_path / "csv")
    src = folder / "log.csv"
    src.write_text(log[0])
    written = src.read_bytes()
    out = folder / "out.mcap"
    check_cli("import csv", ["import", str(src), "--robot", "ever6", "-o", str(out), "--current", "{joint}.i",
                             "-q", *log[1]], [out], valid=lambda p: read_dataset(p))
    # inputs are never modified: the bytes (read_text would turn a drawn lone "\r" into "\n")
    assert src.read_bytes() == written


@QUICK
@given(log=csv_logs())
def test_csv_import(tmp_path, log):
    _csv_property(tmp_path, log)


@pytest.mark.slow
@LONG
@given(log=csv_logs())
def test_csv_import_long(tmp_path, log):
    _csv_property(tmp_path, log)


# --- motors and bounds files -----------------------------------------------------------------------------

MOTOR_KEYS = ["gear_ratio", "torque_constant", "rotor_inertia", "current_limit", "friction", "limits", "velocity",
              "acceleration", "viscous", "coulomb", "torque", "lower", "upper", "bogus"]


def _tree(leaves):
    return st.recursive(leaves, lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(st.sampled_from(MOTOR_KEYS + list(JOINTS)), inner, max_size=4)), max_leaves=12)


@st.composite
def motors_files(draw) -> str:
    entry = st.dictionaries(st.sampled_from(MOTOR_KEYS), _tree(WEIRD), max_size=5)
    data = draw(st.one_of(
        st.fixed_dictionaries({}, optional={"defaults": entry,
                                            "joints": st.dictionaries(st.sampled_from(JOINTS + ("nope",)), entry,
                                                                      max_size=3),
                                            "description": st.text(max_size=5)}),
        _tree(WEIRD)))
    text = yaml.safe_dump(data, allow_unicode=True) if draw(st.booleans()) else draw(st.text(max_size=40))
    return text


def _motors_property(tmp_path: Path, text: str) -> None:
    from sysid.model import load_robot

    path = fresh(tmp_path / "motors") / "motors.yaml"
    path.write_text(text)
    spec = check_library("motors yaml", lambda: load_robot("ever6", motors=path))
    if spec is not None:  # accepted: physical values only
        for motor in spec.motors:  # None: a joint without a motor (an empty file replaces the bundled one)
            assert motor is None or (motor.gear_ratio > 0 and math.isfinite(motor.gear_ratio))


@QUICK
@given(text=motors_files())
def test_motors_files(tmp_path, text):
    _motors_property(tmp_path, text)


@pytest.mark.slow
@LONG
@given(text=motors_files())
def test_motors_files_long(tmp_path, text):
    _motors_property(tmp_path, text)


@pytest.fixture(scope="module")
def ever6_bounds():
    from sysid.estimation.bounds import default_bounds
    from sysid.model import load_robot
    from sysid.regressor import Regressor

    regressor = Regressor(load_robot("ever6"))
    return default_bounds(tuple(regressor.names), regressor.nominal())


@st.composite
def bounds_files(draw) -> tuple[str, str]:
    names = st.sampled_from(["*", "r_*", "l_link1.m", "*.fv", "*.fc", "nothing", "", "[", "r_link2.*"])
    value = st.one_of(st.lists(WEIRD, min_size=0, max_size=3), WEIRD)
    data = draw(st.one_of(st.dictionaries(names, value, max_size=4), _tree(WEIRD)))
    suffix = draw(st.sampled_from([".yaml", ".json"]))
    if draw(st.integers(0, 4)) == 0:
        return draw(st.text(max_size=30)), suffix
    import json

    try:
        text = json.dumps(data) if suffix == ".json" else yaml.safe_dump(data)
    except (TypeError, ValueError):
        text = yaml.safe_dump(data)
    return text, suffix


def _bounds_property(tmp_path: Path, ever6_bounds, case: tuple[str, str]) -> None:
    from sysid.estimation.bounds import apply_bounds_file

    path = fresh(tmp_path / "bounds") / f"bounds{case[1]}"
    path.write_text(case[0])
    result = check_library("bounds file", lambda: apply_bounds_file(ever6_bounds, path))
    if result is not None:  # accepted: every box non-empty, never NaN
        assert not np.isnan(result.lower).any() and not np.isnan(result.upper).any()
        assert (result.lower <= result.upper).all()


@QUICK
@given(case=bounds_files())
def test_bounds_files(tmp_path, ever6_bounds, case):
    _bounds_property(tmp_path, ever6_bounds, case)


@pytest.mark.slow
@LONG
@given(case=bounds_files())
def test_bounds_files_long(tmp_path, ever6_bounds, case):
    _bounds_property(tmp_path, ever6_bounds, case)


# --- damaged MCAP files ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_mcap(tmp_path_factory) -> bytes:
    from sysid.dataset import Dataset, write_dataset

    n, m = 3, 120
    rng = np.random.default_rng(3)
    ds = Dataset(np.arange(m) * 0.01, rng.normal(size=(m, n)), rng.normal(size=(m, n)), rng.normal(size=(m, n)),
                 rng.normal(size=(m, n)), names=("a", "b", "c"), metadata={"rate_hz": 100.0})
    path = tmp_path_factory.mktemp("mcap") / "good.mcap"
    write_dataset(ds, path)
    return path.read_bytes()


@st.composite
def damage(draw, size: int) -> list[tuple[str, int, int]]:
    """Edits of a file of ``size`` bytes: truncations, bit flips, random bytes, zeroed spans."""
    return draw(st.lists(st.tuples(st.sampled_from(["cut", "flip", "insert", "zero"]), st.integers(0, size - 1),
                                   st.integers(0, 255)), min_size=1, max_size=4))


def _apply(data: bytes, edits: list[tuple[str, int, int]]) -> bytes:
    buf = bytearray(data)
    for kind, pos, value in edits:
        pos = min(pos, max(len(buf) - 1, 0))
        if kind == "cut":
            del buf[pos:]
        elif kind == "flip" and buf:
            buf[pos] ^= 1 << (value % 8)
        elif kind == "insert":
            buf[pos:pos] = bytes([value]) * (1 + value % 16)
        elif kind == "zero":
            buf[pos:pos + value] = bytes(len(buf[pos:pos + value]))
    return bytes(buf)


def _mcap_property(tmp_path: Path, data: bytes) -> None:
    from sysid.dataset import iter_dataset_chunks, read_dataset

    folder = fresh(tmp_path / "mcap")
    src = folder / "run.mcap.partial"
    src.write_bytes(data)
    out = folder / "run.mcap"
    check_cli("damaged mcap (recover)", ["recover", str(src), "-o", str(out)], [out],
              valid=lambda p: read_dataset(p))
    check_library("damaged mcap (chunks)", lambda: sum(b.n_samples for b in iter_dataset_chunks(src, 50)))
    assert src.read_bytes() == data


@QUICK
@given(data=st.data())
def test_damaged_mcap(tmp_path, good_mcap, data):
    import warnings

    damaged = _apply(good_mcap, data.draw(damage(len(good_mcap))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _mcap_property(tmp_path, damaged)


@pytest.mark.slow
@LONG
@given(data=st.data())
def test_damaged_mcap_long(tmp_path, good_mcap, data):
    import warnings

    damaged = _apply(good_mcap, data.draw(damage(len(good_mcap))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _mcap_property(tmp_path, damaged)


# --- random option values --------------------------------------------------------------------------------

NUMBER_TEXT = st.one_of(st.sampled_from(["nan", "inf", "-inf", "0", "-0", "-5", "1e9", "1e-9", "abc", "", "1e400",
                                         "0x10", "3", "0.5"]),
                        st.floats(allow_nan=False, allow_infinity=False).map(repr))


@st.composite
def option_values(draw) -> list[str]:
    """A command with one or two option values drawn from the hostile set (mostly refused quickly)."""
    command = draw(st.sampled_from(["scenario", "excite", "reach", "demo", "fit", "inspect"]))
    if command == "scenario":
        name = draw(st.sampled_from(["alpha", "hug", "handshake", "beta"]))
        opt = draw(st.sampled_from(["--duration", "--gain", "--target-width", "--seed"]))
        value = draw(NUMBER_TEXT)
        # keep accepted runs short: a valid duration runs at most 0.05 s of interaction
        return ["scenario", name, "--model", "nominal", f"{opt}={value}"] + (
            [] if opt == "--duration" else ["--duration", "0.05"])
    if command == "excite":
        opt = draw(st.sampled_from(["--rate", "--periods", "--harmonics", "--omega-f", "--window", "--time-limit",
                                    "--max-iter", "--seed"]))
        return ["excite", "ever6", "--preset", "random", "--periods", "1", f"{opt}={draw(NUMBER_TEXT)}"]
    if command == "reach":
        opt = draw(st.sampled_from(["--tmove", "--hold", "--period-ms", "--settle-mm", "--bandwidth",
                                    "--integral-time"]))
        return ["reach", "vsa_torso", "--target", "0.2", "0.1", "-0.05", "--hold", "0.1", "--tmove", "2",
                f"{opt}={draw(NUMBER_TEXT)}"]
    if command == "demo":
        opt = draw(st.sampled_from(["--time-limit", "--periods", "--gain", "--max-iter"]))
        value = draw(NUMBER_TEXT.filter(lambda v: v not in ("3", "0.5")))  # an accepted value would run the demo
        return ["demo", "--quick", f"{opt}={value}"]
    if command == "fit":
        opt = draw(st.sampled_from(["--bounds", "--solver", "--weighting", "--consistency", "--friction", "--cutoff",
                                    "--decimate", "--regularization", "--workers", "--velocity", "--delay"]))
        return ["fit", "ever6", "missing.mcap", f"{opt}={draw(NUMBER_TEXT)}"]
    return ["inspect", "ever6", f"--friction={draw(st.sampled_from(['viscous', 'x', '', 'coulomb,,', 'armature']))}",
            f"--joints={draw(st.sampled_from(['all', '', 'r_joint1', 'r_joint1,r_joint1', ',']))}"]


def _options_property(tmp_path: Path, argv: list[str]) -> None:
    folder = fresh(tmp_path / "opts")
    if argv[0] in ("scenario", "excite", "fit", "demo"):
        name = {"scenario": "s.mcap", "excite": "t.csv", "fit": "p.json", "demo": "demo"}[argv[0]]
        out = folder / name
        argv = [*argv, "-o", str(out)]
        # a scenario that runs but misses its goal (a 0.05 s hug never touches the body) exits 3
        result = check_cli(f"options ({argv[0]})", argv, [] if argv[0] == "demo" else [out],
                           goal_exit=argv[0] == "scenario")
        if argv[0] == "demo":  # a drawn float can be a valid value ("1.0" for --gain): then the demo ran
            assert out.exists() == (result.rc == 0), (result.rc, argv)
    else:
        check_cli(f"options ({argv[0]})", argv, goal_exit=argv[0] == "reach")


@QUICK
@given(argv=option_values())
def test_option_values(tmp_path, argv):
    _options_property(tmp_path, argv)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(argv=option_values())
def test_option_values_long(tmp_path, argv):
    _options_property(tmp_path, argv)
