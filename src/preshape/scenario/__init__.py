"""Scenario files (TOML) to objects: robot, path, limits, plan, plant, controller, learning.

* :mod:`~preshape.scenario.load`: :func:`load` and :class:`Scenario`;
* :mod:`~preshape.scenario.builders`: each table to its object;
* :mod:`~preshape.scenario.fields`: typed table access whose errors name file and field;
* :mod:`~preshape.scenario.inline`: the CLI's inline ``--controller`` and ``--friction``;
* :mod:`~preshape.scenario.learn`: :func:`learn_scenario` (``preshape learn``).

The format is documented in ``docs/scenario.md``.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

# load: imported now, as its module shares its name (importing the module would bind it)
from .load import SECTIONS, Scenario, load

# the other names load their module on first use: loading a scenario to plan does not load
# the learning stack
__getattr__, __dir__ = lazy_namespace(__name__, {
    "builders": ("build_controller", "build_friction", "build_path", "build_plant", "build_robot"),
    "fields": ("Fields",),
    "inline": ("fell_back_joints", "learned_shaping", "parse_controller", "parse_friction"),
    "learn": ("learn_scenario",),
})

if TYPE_CHECKING:
    from .builders import build_controller, build_friction, build_path, build_plant, build_robot
    from .fields import Fields
    from .inline import fell_back_joints, learned_shaping, parse_controller, parse_friction
    from .learn import learn_scenario

__all__ = ["Fields", "SECTIONS", "Scenario", "build_controller", "build_friction", "build_path",
           "fell_back_joints", "learned_shaping",
           "build_plant", "build_robot", "learn_scenario", "load", "parse_controller",
           "parse_friction"]
