"""read_log, observe and Regressor against the CLI's files, bit for bit, and their errors."""

import csv
import importlib
import importlib.util
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

import aerobat
from conftest import run

Array = npt.NDArray[np.float64]


def parse_csv(path: Path) -> dict[str, Array]:
    """An independent reader: Python's csv module and float() (correctly rounded)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: np.array([float(r[k]) for r in body]) for k, name in enumerate(header)}


def same_bits(a: dict[str, Array], b: dict[str, Array]) -> None:
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == np.float64 and b[k].dtype == np.float64, k
        assert a[k].tobytes() == b[k].tobytes(), k


def test_read_log_returns_every_column_in_file_order(log_path: Path) -> None:
    log = aerobat.read_log(log_path)
    assert list(log)[:4] == ["t", "freq_hz", "wind_mps", "pitch_deg"]
    assert {"r00", "q_p_L", "qd_f_R", "tau_e_L", "lc_fz", "aero_fz"} <= set(log)
    assert all(a.shape == (2101,) for a in log.values())
    same_bits(log, parse_csv(log_path))
    same_bits(aerobat.read_log(str(log_path)), log)


def test_read_log_frame(log_path: Path) -> None:
    if importlib.util.find_spec("pandas") is None:
        with pytest.raises(ImportError, match="read_log_frame needs pandas"):
            aerobat.read_log_frame(log_path)
        return
    frame = aerobat.read_log_frame(log_path)
    log = aerobat.read_log(log_path)
    assert list(frame.columns) == list(log)
    for k, a in log.items():
        assert frame[k].to_numpy().tobytes() == a.tobytes()


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def cli_read_error(cli: Path, mlp_path: Path, path: Path) -> str:
    """The message `aerobat predict` (the strict reader) prints for a bad log."""
    done = run(cli, "predict", "--mlp", str(mlp_path), "--log", str(path), "--out", str(path) + ".out")
    assert done.returncode != 0
    line = done.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    return line.removeprefix("error: ")


@pytest.mark.parametrize(
    "text, expected",
    [
        ("t,a\n0,1\n1,nan\n", ":3: column 'a': "),
        ("t,a\n0,1\n0,2\n", ":3: column 't': "),
        ("t,a\n0,1\n1,x\n", ":3: column 'a': "),
        ("t,a\n0,1\n1,2", ":3"),
        ("t,a\n0,1\n1,2,3\n", ":3"),
        ("t,t\n0,1\n", ":1: column 't': duplicate column name"),
        ("", ":1: empty file"),
        ("a\n1\n", "column 't'"),
    ],
)
def test_read_log_errors_are_the_clis(
    cli: Path, mlp_path: Path, tmp_path: Path, text: str, expected: str
) -> None:
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(ValueError) as info:
        aerobat.read_log(path)
    ours = str(info.value)
    assert ours.startswith(str(path)) and expected in ours, ours
    assert ours == cli_read_error(cli, mlp_path, path)


def test_missing_files(tmp_path: Path) -> None:
    missing = tmp_path / "nope.csv"
    with pytest.raises(FileNotFoundError, match="nope.csv: no such file"):
        aerobat.read_log(missing)
    with pytest.raises(FileNotFoundError):
        aerobat.observe(missing)
    with pytest.raises(FileNotFoundError):
        aerobat.Regressor.load(tmp_path / "nope.json")


@pytest.mark.parametrize(
    "mode, flags",
    [
        ("loadcell", {}),
        ("free", {}),
        ("joints", {}),
        ("loadcell", {"velocity": "log", "smoothing": "causal", "gain": 800.0}),
        ("loadcell", {"velocity_window": 0.004, "gain": 300.0}),
    ],
)
def test_observe_equals_the_cli_file_bit_for_bit(
    cli: Path, log_path: Path, tmp_path: Path, mode: str, flags: dict[str, object]
) -> None:
    out = tmp_path / "observed.csv"
    args = ["observe", "--log", str(log_path), "--mode", mode, "--out", str(out)]
    for k, v in flags.items():
        args += [f"--{k.replace('_', '-')}", str(v)]
    done = run(cli, *args)
    assert done.returncode == 0, done.stderr
    expected = parse_csv(out)
    assert list(expected) == (["t", "fx", "fy", "fz"] + ([] if mode == "joints" else ["tx", "ty", "tz"]))
    ours = aerobat.observe(log_path, mode=mode, **flags)  # type: ignore[arg-type]
    same_bits(ours, expected)
    same_bits(ours, aerobat.read_log(out))
    # From columns in memory: the same numbers.
    same_bits(aerobat.observe(aerobat.read_log(log_path), mode=mode, **flags), ours)  # type: ignore[arg-type]


def test_observe_accepts_a_dataframe(log_path: Path) -> None:
    if importlib.util.find_spec("pandas") is None:
        pytest.skip("pandas is not installed")
    frame = aerobat.read_log_frame(log_path)
    same_bits(aerobat.observe(frame), aerobat.observe(log_path))


def test_observe_errors(log_path: Path) -> None:
    log = aerobat.read_log(log_path)
    cases: list[tuple[dict[str, object], str]] = [
        ({"mode": "sideways"}, "unknown mode 'sideways' (expected free, loadcell or joints)"),
        ({"gain": 0.0}, "gain must be positive, got 0"),
        ({"gain": float("nan")}, "gain must be positive, got NaN"),
        ({"velocity": "fast"}, "unknown velocity 'fast' (expected zero-phase or log)"),
        ({"velocity_window": -1.0}, "velocity_window must be positive, got -1"),
        ({"smoothing": "none"}, "unknown smoothing 'none' (expected zero-phase or causal)"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError) as info:
            aerobat.observe(log, **kwargs)  # type: ignore[arg-type]
        assert str(info.value) == message
    missing = dict(log)
    del missing["lc_fz"]
    with pytest.raises(ValueError, match=r"column 'lc_fz': required column is missing"):
        aerobat.observe(missing)
    # The free mode does not need the load cell.
    aerobat.observe(missing, mode="free")
    bad = dict(log)
    bad["q_p_L"] = bad["q_p_L"].copy()
    bad["q_p_L"][10] = np.inf
    with pytest.raises(ValueError, match=r"<memory>: column 'q_p_L': .*not finite"):
        aerobat.observe(bad)
    backwards = dict(log)
    backwards["t"] = backwards["t"][::-1].copy()
    with pytest.raises(ValueError, match=r"<memory>: column 't': "):
        aerobat.observe(backwards)
    short = dict(log)
    short["px"] = short["px"][:-1]
    with pytest.raises(ValueError, match=r"<memory>: column 'px': has 2100 values, expected 2101"):
        aerobat.observe(short)
    ints = dict(log)
    ints["wind_mps"] = np.ones(2101, dtype=np.int64)
    with pytest.raises(ValueError, match=r"column 'wind_mps': expected float64 values, got dtype int64"):
        aerobat.observe(ints)
    flat = dict(log)
    flat["px"] = np.zeros((2101, 1))
    with pytest.raises(ValueError, match=r"column 'px': expected a 1-D array, got shape \(2101, 1\)"):
        aerobat.observe(flat)
    with pytest.raises(ValueError, match="log: expected a path"):
        aerobat.observe(42)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="column names must be strings"):
        aerobat.observe({1: log["t"]})  # type: ignore[dict-item]
    # A non-contiguous column is fine for a log (it is copied).
    strided = dict(log)
    strided["px"] = np.repeat(log["px"], 2)[::2]
    same_bits(aerobat.observe(strided), aerobat.observe(log))


def test_regressor_equals_the_cli_bit_for_bit(
    cli: Path, mlp_path: Path, log_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "predicted.csv"
    done = run(cli, "predict", "--mlp", str(mlp_path), "--log", str(log_path), "--out", str(out))
    assert done.returncode == 0, done.stderr
    model = aerobat.Regressor.load(mlp_path)
    assert model.features == "phase"
    assert model.inputs == ["sin_phi", "cos_phi", "sin_2phi", "cos_2phi", "freq_hz", "pitch_deg", "wind_mps"]
    assert model.columns == ["t", "freq_hz", "pitch_deg", "wind_mps"]
    assert set(model.columns) <= set(aerobat.read_log(log_path))
    ours = model.predict(log_path)
    same_bits(ours, parse_csv(out))
    same_bits(model.predict(aerobat.read_log(log_path)), ours)
    assert "phase" in repr(model)


def test_regressor_errors(mlp_path: Path, log_path: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        aerobat.Regressor.load(write(tmp_path / "bad.json", "{not json"))
    with pytest.raises(ValueError):
        aerobat.Regressor.load(write(tmp_path / "empty.json", "{}"))
    model = aerobat.Regressor.load(mlp_path)
    log = aerobat.read_log(log_path)
    del log["freq_hz"]
    with pytest.raises(ValueError, match=r"column 'freq_hz': required column is missing"):
        model.predict(log)
