"""The example script runs headless, with or without matplotlib."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "observe_log.py"


def test_example_runs_headless(log_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "fz.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("DISPLAY", None)
    done = subprocess.run(
        [sys.executable, str(EXAMPLE), str(log_path), "--out", str(out)],
        capture_output=True, text=True, env=env, check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "observer vs truth after 0.05 s: RMSE Fz" in done.stdout
    if importlib.util.find_spec("matplotlib") is None:
        assert "matplotlib is not installed; skipping the plot" in done.stdout
        assert not out.exists()
    else:
        assert out.stat().st_size > 10_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
