"""The examples run as a user runs them, on coarse settings."""

import csv
import pathlib
import subprocess
import sys

import flexslew as fs
from conftest import FAST

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
FAST_ARGS = ["--steps", "60", "--knots", "9", "--path-rms", "5e-3", "--rest", "joints"]


def test_plot_example_writes_a_png(tmp_path):
    out = tmp_path / "optimum.png"
    p = subprocess.run([sys.executable, EXAMPLES / "plot_optimum.py", *FAST_ARGS, "--out", out], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_dask_example_on_a_local_cluster_matches_optimize(tmp_path):
    out = tmp_path / "study.csv"
    p = subprocess.run(
        [sys.executable, EXAMPLES / "dask_sweep.py", "--cases", "3", "--workers", "2", *FAST_ARGS, "--out", out],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    rows = {int(r["case"]): r for r in csv.DictReader(out.open())}
    assert sorted(rows) == [0, 1, 2]
    # Case 0 is the default line with the default tip mass: the same optimum, to the digit.
    direct = fs.optimize(fs.Robot.default(), **FAST)
    assert float(rows[0]["t_f"]) == direct.t_f
    assert rows[0]["status"] == direct.status
    # Case 1 has a heavier tip (0.2 kg): a longer minimum time on the same line.
    assert float(rows[1]["t_f"]) > float(rows[0]["t_f"])
