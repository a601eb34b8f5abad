"""The cost of calling optimize from Python against the CLI's solve, on the same problem.

    python python/benchmarks/overhead.py [--repeat 5] [--default]

For each repeat (alternating, so both see the same machine load): the CLI
`flexslew optimize --json` and `flexslew.optimize(...)` on the same settings. The figure
of merit is the wall time around the call over the solve's own time (`solve_seconds`,
measured inside the library): for Python the call's overhead (argument conversion, GIL
release, result conversion), for the CLI the process start, robot parsing and JSON output.
The two solves do identical work (the same simulations and iterations, checked).
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import time

import flexslew

REPO = pathlib.Path(__file__).resolve().parents[2]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--default", action="store_true", help="the default problem (200 steps, 21 knots)")
    a = p.parse_args()
    exe = os.environ.get("FLEXSLEW_BIN", str(REPO / "target" / "release" / "flexslew"))
    if a.default:
        kw, flags = {}, []
    else:
        kw = dict(steps=60, knots=9, path_rms=5e-3, rest="joints")
        flags = ["--steps", "60", "--knots", "9", "--path-rms-mm", "5", "--rest", "joints"]
    py_ratio, cli_ratio, py_over, cli_over = [], [], [], []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        out = subprocess.run([exe, "optimize", *flags, "--json"], capture_output=True, text=True, check=True).stdout
        cli_wall = time.perf_counter() - t0
        cli = json.loads(out)
        t0 = time.perf_counter()
        r = flexslew.optimize(flexslew.Robot.default(), **kw)
        py_wall = time.perf_counter() - t0
        assert r.work["simulations"] == cli["work"]["simulations"] and r.t_f == cli["t_f"]
        py_ratio.append(py_wall / r.solve_seconds)
        cli_ratio.append(cli_wall / cli["solve_seconds"])
        py_over.append(py_wall - r.solve_seconds)
        cli_over.append(cli_wall - cli["solve_seconds"])
    print(f"problem: {'default' if a.default else 'steps 60, knots 9, path 5 mm, rest joints'}; "
          f"{cli['work']['simulations']} simulations, {cli['iterations']} iterations per solve; load {os.getloadavg()[0]:.1f}")
    print(f"Python call wall / solve_seconds: median {statistics.median(py_ratio):.4f} "
          f"(overhead {1e3 * statistics.median(py_over):.2f} ms)")
    print(f"CLI process wall / solve_seconds: median {statistics.median(cli_ratio):.4f} "
          f"(overhead {1e3 * statistics.median(cli_over):.2f} ms)")


if __name__ == "__main__":
    main()
