"""flexslew: minimum-time straight-line slews of flexible-link robot arms.

The library's stages, from Python (numpy arrays in and out):

- ``Robot.default()``, ``Robot.from_toml(path_or_text)``, ``robot.to_toml()``,
  ``robot.with_overrides({...})``;
- ``modes(robot)``: linearized natural frequencies and mode shapes;
- ``simulate(robot, torques)``: the arm's response to joint torques;
- ``optimize(robot, **settings)``: the minimum-time trajectory (an ``OptimizeResult``);
- ``testbed(robot, trajectory, strategy)``: a run on the virtual testbed;
- ``identify(log)``: the servo operator fitted to a log;
- ``precompensate(robot, trajectory, hub_tf=...)``: servo commands;
- ``run(robot, out)``: the whole pipeline into a folder.

Errors are ``FlexslewError`` subclasses carrying the library's messages:
``RobotFileError`` (with ``line`` and ``field``), ``InputError``, ``PlanError``,
``StageError``. Long calls release the GIL; ``optimize`` and ``run`` stop on Ctrl-C
(KeyboardInterrupt). Documentation: ``docs/python.md`` in the repository.
"""

from ._flexslew import (
    Commands,
    FlexslewError,
    InputError,
    OptimizeResult,
    PlanError,
    Robot,
    RobotFileError,
    StageError,
    TestbedRun,
    Trajectory,
    __version__,
    identify,
    modes,
    optimize,
    optimize_defaults,
    precompensate,
    run,
    simulate,
    testbed,
)

__all__ = [
    "Commands",
    "FlexslewError",
    "InputError",
    "OptimizeResult",
    "PlanError",
    "Robot",
    "RobotFileError",
    "StageError",
    "TestbedRun",
    "Trajectory",
    "__version__",
    "identify",
    "modes",
    "optimize",
    "optimize_defaults",
    "precompensate",
    "run",
    "simulate",
    "testbed",
]
