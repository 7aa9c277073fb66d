"""Scenario files (TOML): robot, path, limits, planning grid, plant, controller model.

The format is documented in ``docs/scenario.md``. Every error is a
:class:`~preshape.exceptions.ScenarioError` whose one-line message names the file and the
field (``robot.limits.tau_max``), the value and what was expected.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path


from .. import controllers as C
from ..exceptions import PreshapeError, ScenarioError
from ..paths.base import JointPath
from ..plants.base import Plant
from ..robots.base import Robot
from ..timeopt.result import TimeOptimalResult
from ..timeopt.solve import solve
from .builders import build_controller, build_path, build_plant, build_robot
from .builtin import scenario_path
from .fields import Fields
from .planning import plan_constraints

SECTIONS = {"name", "description", "robot", "path", "plan", "plant", "preshape", "learn"}


@dataclass
class Scenario:
    """A loaded scenario: the objects it describes (built lazily where costly).

    Attributes
    ----------
    name : str
        The scenario's ``name`` (default: the file's stem).
    source : str
        The scenario file, named in every error message.
    robot : Robot
        The robot of ``[robot]``, with its friction and limits.
    path : JointPath
        The path of ``[path]``.
    n_grid : int
        Grid points of the time-optimal solve (``[plan].n_grid``).
    dt : float
        Control period, s (``[plan].dt``; the default of the plant and controllers).
    plan_friction : bool
        Whether the time-optimal solve includes the robot's friction (``[plan].friction``).
    plan_limits : list of Constraint
        The planning limits of ``[plan]`` (fractions of the robot's hardware limits,
        :mod:`preshape.scenario.planning`).
    plant_table : dict or None
        The raw ``[plant]`` table (built by :meth:`plant`), or None.
    shape_table : dict or None
        The raw ``[preshape]`` table (see :meth:`controller_model`), or None.
    learn_table : dict or None
        The raw ``[learn]`` table, or None.
    raw : dict
        The whole parsed TOML document.
    """

    name: str
    source: str
    robot: Robot
    path: JointPath
    n_grid: int = 1000
    dt: float = 1e-3
    plan_friction: bool = True
    plan_limits: list = field(default_factory=list)
    plant_table: dict | None = None
    shape_table: dict | None = None
    learn_table: dict | None = None
    raw: dict = field(default_factory=dict)

    def plan(self) -> TimeOptimalResult:
        """Solve the time-optimal problem of the scenario (``preshape.timeopt.solve``) under
        its planning limits (:attr:`plan_limits`)."""
        return solve(self.robot, self.path, n_grid=self.n_grid, friction=self.plan_friction,
                     constraints=list(self.plan_limits) or None)

    def plant(self) -> Plant:
        """Build the scenario's plant (``[plant]``)."""
        if self.plant_table is None:
            raise ScenarioError(f"{self.source}: plant: missing table (needed to run)")
        return build_plant(Fields(self.plant_table, "plant", self.source), self.robot, self.dt)

    def controller_model(self) -> C.Controller | None:
        """The controller model used for preshaping (``[preshape].controller``), or None."""
        if self.shape_table is None:
            return None
        f = Fields(self.shape_table, "preshape", self.source)
        c = f.sub("controller", required=True)
        return build_controller(c, self.robot.n_joints, self.dt)


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or path-like
        The TOML scenario file (format in ``docs/scenario.md``, ``preshape help
        scenario``), or ``builtin:NAME`` for a shipped one
        (:func:`~preshape.scenario.builtin.scenario_path`).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        A one-line message naming the file and the field.
    """
    path = scenario_path(path)
    src = str(path)
    try:
        raw = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"{src}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{src}: invalid TOML: {exc}") from None
    top = Fields(raw, "", src)
    for key in raw:
        if key not in SECTIONS:
            top.fail(key, f"unknown section; expected one of {', '.join(sorted(SECTIONS))}")
    try:
        robot = build_robot(top.sub("robot", required=True))
        path_obj = build_path(top.sub("path", required=True), robot)
        plan = top.sub("plan") or Fields({}, "plan", src)
        n_grid = plan.num("n_grid", 1000, positive=True, integer=True)
        dt = plan.num("dt", 1e-3, positive=True)
        fr = plan.get("friction", True)
        if not isinstance(fr, bool):
            plan.fail("friction", f"expected true or false, got {fr!r}")
        limits = plan_constraints(plan, robot)
        plan.check_unknown()
    except ScenarioError:
        raise
    except PreshapeError as exc:
        # errors raised while building (e.g. an unreachable path point) keep their text
        raise ScenarioError(f"{src}: {exc}") from None
    return Scenario(
        name=str(raw.get("name", path.stem)),
        source=src,
        robot=robot,
        path=path_obj,
        n_grid=n_grid,
        dt=dt,
        plan_friction=fr,
        plan_limits=limits,
        plant_table=raw.get("plant"),
        shape_table=raw.get("preshape"),
        learn_table=raw.get("learn"),
        raw=raw,
    )


