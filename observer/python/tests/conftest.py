"""Fixtures: the built `aerobat` binary and a small generated log with a trained MLP."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def cli() -> Path:
    """The CLI built by `cargo build --release` (AEROBAT_BIN overrides the path)."""
    path = Path(os.environ.get("AEROBAT_BIN", REPO / "target" / "release" / "aerobat"))
    if not path.is_file():
        pytest.fail(f"{path} not found: run `cargo build --release` first (or set AEROBAT_BIN)")
    return path


def run(cli: Path, *args: str, stdin: str = "") -> subprocess.CompletedProcess[str]:
    """Runs the CLI; returns the finished process (check=False, text output)."""
    return subprocess.run(
        [str(cli), *args], input=stdin, capture_output=True, text=True, check=False
    )


@pytest.fixture(scope="session")
def logdir(cli: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tethered condition (3 Hz, 1 m/s, pitch 0), 0.3 s at 7 kHz, from `aerobat generate`."""
    out = tmp_path_factory.mktemp("logs")
    done = run(cli, "generate", "--grid", "f=3:wind=1:pitch=0", "--seconds", "0.3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="session")
def log_path(logdir: Path) -> Path:
    """The generated log."""
    return logdir / "cond_000.csv"


@pytest.fixture(scope="session")
def mlp_path(cli: Path, logdir: Path) -> Path:
    """A small MLP (2x64, phase features, 2 epochs) trained by `aerobat train` on the log."""
    out = logdir / "mlp.json"
    done = run(
        cli, "train", "--data", str(logdir), "--out", str(out), "--epochs", "2",
        "--preset", "paper-method", "--features", "phase",
    )
    assert done.returncode == 0, done.stderr
    return out
