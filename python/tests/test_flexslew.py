"""The Python package against the CLI (same input, same JSON) and against physics."""

import json
import math
import pickle
import threading
import _thread
import time

import numpy as np
import pytest

import flexslew as fs
from conftest import FAST, FAST_CLI

# Summary fields that are wall-clock times (differ run to run).
# Times, and the speculative trials' simulations (how far a cancelled one got depends on the
# threads' timing).
TIMINGS = {"solve_seconds", "simulation_seconds", "sensitivity_seconds", "hessian_seconds", "solver_seconds", "seconds", "speculative_seconds", "speculative_simulations"}


def assert_same(a, b, path="summary"):
    """Equal JSON values; floats to 1e-12 relative (the same computation), timings skipped."""
    if isinstance(a, dict):
        assert set(a) == set(b), f"{path}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            if k not in TIMINGS:
                assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300), f"{path}: {a} != {b}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    """A robot file that is not the default (heavier tip, other torque limit), on disk."""
    robot = fs.Robot.default().with_overrides({"tip_mass": 0.15, "motor.hub.torque_max": 6.5})
    path = tmp_path_factory.mktemp("arm") / "arm.toml"
    path.write_text(robot.to_toml())
    return path


@pytest.fixture(scope="module")
def optimum(arm):
    return fs.optimize(fs.Robot.from_toml(arm), **FAST)


def test_optimize_equals_the_cli_json(cli, arm, optimum):
    expected = json.loads(cli("optimize", "--robot", arm, *FAST_CLI, "--json"))
    assert_same(expected, optimum.summary)
    assert_same(expected, json.loads(optimum.to_json()))
    # Typed arrays agree with the summary.
    assert optimum.t_f == optimum.x[0] == optimum.summary["t_f"]
    assert optimum.knots.shape == (2, FAST["knots"])
    assert optimum.converged is expected["converged"]


def test_optimize_defaults_are_the_cli_defaults(cli):
    help_text = cli("optimize", "--help")
    d = fs.optimize_defaults()
    for flag, key in [("--knots", "knots"), ("--steps", "steps"), ("--sqp-iterations", "sqp_iterations")]:
        assert f"[default: {d[key]}]" in help_text.split(flag, 1)[1].split("\n  -", 1)[0], flag


def test_trajectory_starts_at_rest_at_a_on_the_undeformed_arm(arm, optimum):
    """Forward kinematics of the first sample's joint angles is A (the arm starts at rest,
    undeformed), and the samples are on a uniform 1 kHz grid."""
    robot = fs.Robot.from_toml(arm)
    tr = optimum.trajectory
    a = tr.array
    assert a.shape == (len(tr), 11)
    t, q1, q2 = tr["t"], tr["q1"], tr["q2"]
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=1e-9)
    # Link lengths from the robot file: hub to elbow and elbow to tip (chain order).
    import tomllib

    chain = tomllib.loads(robot.to_toml())["chain"]
    j = [c["kind"] for c in chain].index("joint")
    l1 = sum(c["length"] for c in chain[:j])
    l2 = sum(c["length"] for c in chain[j + 1 :])
    x = l1 * math.cos(q1[0]) + l2 * math.cos(q1[0] + q2[0])
    y = l1 * math.sin(q1[0]) + l2 * math.sin(q1[0] + q2[0])
    start = robot.maneuver["start"]
    assert math.hypot(x - start[0], y - start[1]) < 1e-9
    assert math.hypot(tr["tip_x"][0] - start[0], tr["tip_y"][0] - start[1]) < 1e-9
    assert abs(tr["q1dot"][0]) < 1e-12 and abs(tr["q2dot"][0]) < 1e-12
    # The torques respect the limits (Eq. 2: tau = tau_max sin alpha).
    tau_max = robot.torque_max
    assert np.all(np.abs(tr["tau1"]) <= tau_max[0] * (1 + 1e-12))
    assert np.all(np.abs(tr["tau2"]) <= tau_max[1] * (1 + 1e-12))
    # Round trip through an array.
    back = fs.Trajectory.from_array(a)
    np.testing.assert_array_equal(back.array, a)


def test_testbed_equals_the_cli_and_precompensation_tracks_better(cli, arm, optimum, tmp_path):
    robot = fs.Robot.from_toml(arm)
    path = tmp_path / "trajectory.csv"
    optimum.trajectory.write_csv(path)
    b = fs.testbed(robot, fs.Trajectory.from_csv(path), "B")
    expected = json.loads(cli("testbed", "--robot", arm, "--trajectory", path, "--strategy", "b", "--json"))
    assert_same(expected, b.metrics)
    assert b.log.shape[1] == len(fs.TestbedRun.LOG_COLUMNS) == 15
    # The servo-model inverse on both joints (the robot's own servo loops) tracks the
    # line far better than the uncompensated servos (measured on this test's coarse
    # optimum, joint rest rows, levels of 60, 240 and 960 steps, with the 2.5 Hz servos:
    # 0.44 of B's RMS deviation; 0.21 on the earlier 60/120/240-step optimum).
    p = fs.precompensate(robot, optimum.trajectory, servo_model=True)
    c = fs.testbed(robot, optimum.trajectory, "C", p["commands"])
    assert c.metrics["rms_tip_deviation_m"] < 0.5 * b.metrics["rms_tip_deviation_m"]
    # The identified hub operator: its DC gain near 1 (a PD loop holds a constant command).
    fit = fs.identify(b, joint=1)
    assert abs(fit["dc_gain"] - 1.0) < 0.05
    assert fit["simulated"].shape[0] == fit["samples"]


def test_modes_equal_the_cli(cli):
    expected = json.loads(cli("modes", "--json", "--count", "4", "--elbow-deg", "30"))
    m = fs.modes(fs.Robot.default(), elbow_angle=math.radians(30), count=4)
    np.testing.assert_allclose(m["frequencies_hz"], expected["frequencies_hz"], rtol=1e-12)
    np.testing.assert_allclose(m["shapes"].T, np.array(expected["shapes"]), rtol=1e-9, atol=1e-12)


def test_simulate_conserves_energy():
    """The design model is undamped: the energy equals the work of the joint torques."""
    torques = [[0.0, 2.0, -0.5], [0.2, 2.0, -0.5], [0.2001, 0.0, 0.0], [0.5, 0.0, 0.0]]  # any array-like
    s = fs.simulate(fs.Robot.default(), torques)
    assert s["t"][-1] == pytest.approx(0.5)
    assert s["energy"][-1] > 0.1
    np.testing.assert_allclose(s["energy"], s["work"], rtol=1e-3, atol=1e-6)
    # After the torques stop, the energy stays constant.
    after = s["energy"][s["t"] > 0.21]
    assert np.ptp(after) < 1e-3 * after.mean()


def test_bad_robot_file_raises_with_line_and_field(tmp_path):
    text = fs.Robot.default().to_toml().replace("torque_max = 2.25", "torque_max = -1.0")
    with pytest.raises(fs.RobotFileError) as e:
        fs.Robot.from_toml(text)
    assert e.value.field == "motor.elbow.torque_max"
    assert text.splitlines()[e.value.line - 1].strip().startswith("torque_max = -1.0")
    assert "motor.elbow.torque_max" in str(e.value)
    with pytest.raises(fs.RobotFileError) as e:
        fs.Robot.from_toml("name = \n")
    assert e.value.line == 1
    with pytest.raises(fs.InputError, match="cannot read robot file"):
        fs.Robot.from_toml(tmp_path / "missing.toml")
    with pytest.raises(fs.RobotFileError, match="no_such_field"):
        fs.Robot.default().with_overrides({"motor.hub.no_such_field": 1.0})


def test_bad_settings_and_maneuvers_raise(optimum):
    with pytest.raises(fs.InputError, match="steps"):
        fs.optimize(steps=2)
    with pytest.raises(fs.InputError, match="rest"):
        fs.optimize(rest="sideways")
    with pytest.raises(fs.RobotFileError) as e:
        fs.Robot.default().with_overrides({"maneuver.end": [2.0, 0.0]})
    assert e.value.field == "maneuver.end" and "reaches" in str(e.value)
    with pytest.raises(fs.PlanError, match="torque limits"):
        fs.optimize(max_final_time=0.1, **FAST)
    with pytest.raises(fs.InputError, match=r"shape \(n, 3\)"):
        fs.simulate(None, np.zeros((4, 2)))
    with pytest.raises(fs.InputError, match="at least 2"):
        fs.Trajectory.from_array(np.zeros((0, 11)))
    with pytest.raises(fs.InputError, match="needs commands"):
        fs.testbed(None, optimum.trajectory, "C")
    with pytest.raises(fs.InputError, match="settle_time"):
        fs.testbed(None, optimum.trajectory, "B", settle_time=-1.0)
    assert issubclass(fs.PlanError, fs.FlexslewError)


def test_robot_pickles_as_its_robot_file():
    r = fs.Robot.default().with_overrides({"tip_mass": 0.0})
    back = pickle.loads(pickle.dumps(r))
    assert back == r and back.to_toml() == r.to_toml()


def test_ctrl_c_interrupts_optimize_and_the_gil_is_released():
    """A timer thread (which needs the GIL while optimize runs) raises SIGINT in the main
    thread; optimize stops at its next iteration with KeyboardInterrupt."""
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        fs.optimize()  # the default problem: several seconds
    elapsed = time.monotonic() - start
    timer.join()
    assert elapsed < 5.0, elapsed
