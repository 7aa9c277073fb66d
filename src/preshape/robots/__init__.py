"""Robot models: the :class:`Robot` interface, planar arms and URDF/MJCF arms.

* :mod:`~preshape.robots.base`: the interface (dynamics, friction, kinematics, limits)
  and the validators shared by every stage;
* :mod:`~preshape.robots.planar`: planar two-joint arms (serial and parallelogram);
* :mod:`~preshape.robots.pinocchio_robot`: any serial arm from URDF or MJCF (extra
  ``pinocchio``).

The paper's arms are in :mod:`preshape.presets`.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

# each name loads its module on first use: a planar arm does not load the rigid-body kernels
__getattr__, __dir__ = lazy_namespace(__name__, {
    "base": ("Friction", "JointLimits", "Robot"), "pinocchio_robot": ("PinocchioRobot",),
    "planar": ("Link", "ParallelogramLinks", "PlanarArm"),
})

if TYPE_CHECKING:
    from .base import Friction, JointLimits, Robot
    from .pinocchio_robot import PinocchioRobot
    from .planar import Link, ParallelogramLinks, PlanarArm

__all__ = ["Friction", "JointLimits", "Link", "ParallelogramLinks", "PinocchioRobot",
           "PlanarArm", "Robot"]
