"""A design study on a Dask cluster through the Python package: every case (a line and a
tip mass) is one `flexslew.optimize` on a worker; the rows come back as they finish.

    python python/examples/dask_sweep.py --out study.csv                 # a LocalCluster
    python python/examples/dask_sweep.py --scheduler tcp://host:8786     # an existing cluster
    python python/examples/dask_sweep.py --cases 3 --steps 60 --knots 9 --rest joints  # quick

The workers need the flexslew package installed (the same wheel everywhere). A case that
fails (e.g. a line out of reach) is a row with its status and reason, as in
`flexslew sweep`.
"""

import argparse
import csv
import itertools
import sys

import flexslew

COLUMNS = ["case", "start_x", "start_y", "end_x", "end_y", "tip_mass", "status", "reason", "t_f", "rigid_bound_t_f", "path_rms_m", "solve_seconds"]


def cases(n):
    """Up to n cases: vertical lines 1 m long at several x, and two tip masses."""
    xs = [0.8, 0.7, 0.6, 0.9, 0.5]
    masses = [0.1, 0.2]
    grid = itertools.product(xs, masses)
    return [
        {"case": i, "start": (x, -0.5), "end": (x, 0.5), "tip_mass": m}
        for i, (x, m) in enumerate(itertools.islice(grid, n))
    ]


def solve(case, robot_toml, settings):
    """One case on a worker: the robot with the case's values, one optimize, one row."""
    row = {"case": case["case"], "start_x": case["start"][0], "start_y": case["start"][1], "end_x": case["end"][0], "end_y": case["end"][1], "tip_mass": case["tip_mass"]}
    try:
        robot = flexslew.Robot.from_toml(robot_toml).with_overrides(
            {"maneuver.start": list(case["start"]), "maneuver.end": list(case["end"]), "tip_mass": case["tip_mass"]}
        )
        r = flexslew.optimize(robot, **settings)
        row.update(status=r.status, reason=r.reason, t_f=r.t_f, rigid_bound_t_f=r.rigid_bound_t_f, path_rms_m=r.path_rms_m, solve_seconds=r.solve_seconds)
    except flexslew.FlexslewError as e:
        row.update(status="failed", reason=str(e))
    return row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (one thread each)")
    p.add_argument("--cases", type=int, default=10)
    p.add_argument("--robot", help="base robot file (default: the embedded arm)")
    p.add_argument("--steps", type=int)
    p.add_argument("--knots", type=int)
    p.add_argument("--rest")
    p.add_argument("--path-rms", type=float)
    p.add_argument("--out", default="study.csv")
    a = p.parse_args(argv)

    from dask.distributed import Client, LocalCluster, as_completed

    robot = flexslew.Robot.from_toml(a.robot) if a.robot else flexslew.Robot.default()
    settings = {k: v for k, v in dict(steps=a.steps, knots=a.knots, rest=a.rest, path_rms=a.path_rms).items() if v is not None}
    cluster = None
    if a.scheduler:
        client = Client(a.scheduler)
    else:
        # One thread per worker process: each case runs on one core.
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = client.map(solve, cases(a.cases), robot_toml=robot.to_toml(), settings=settings, pure=False)
        rows = []
        with open(a.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            for fut in as_completed(futures):
                row = fut.result()
                w.writerow(row)
                f.flush()
                rows.append(row)
                print(f"case {row['case']}: {row['status']} t_f = {row.get('t_f', '')}", file=sys.stderr)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    print(f"{len(rows)} cases in {a.out}")
    return rows


if __name__ == "__main__":
    main()
