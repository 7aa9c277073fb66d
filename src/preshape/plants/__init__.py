"""Plants: a robot under its own feedback controller (simulated, in MuJoCo, or real).

* :mod:`~preshape.plants.base`: the :class:`Plant` interface and its timing conventions;
* :mod:`~preshape.plants.simulated`: :class:`SimulatedPlant` (compiled kernels in
  :mod:`~preshape.plants.kernels`, :mod:`~preshape.plants.kernels_planar`, parameter
  layout in :mod:`preshape.plants._layout`), with :class:`Unmodeled` dynamics;
* :mod:`~preshape.plants.mujoco_plant`: :class:`MujocoPlant` (extra ``mujoco``, imported
  when a plant is built); model access in :mod:`~preshape.plants.mujoco_model`, the
  equivalent planar arm of an MJCF arm in :mod:`~preshape.plants.mujoco_arm`;
* :mod:`~preshape.plants.command`: :class:`CommandPlant`, a real robot through a user
  command, and :func:`load_run` for recorded runs.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

# each name loads its module on first use: a simulated plant does not load MuJoCo's model code
__getattr__, __dir__ = lazy_namespace(__name__, {
    "base": ("Plant",), "command": ("CommandPlant", "load_run"),
    "mujoco_arm": ("planar_arm_from_mjcf",), "mujoco_model": ("default_model_path", "servo_gains"),
    "mujoco_plant": ("MujocoPlant",), "simulated": ("SimulatedPlant", "Unmodeled"),
})

if TYPE_CHECKING:
    from .base import Plant
    from .command import CommandPlant, load_run
    from .mujoco_arm import planar_arm_from_mjcf
    from .mujoco_model import default_model_path, servo_gains
    from .mujoco_plant import MujocoPlant
    from .simulated import SimulatedPlant, Unmodeled

__all__ = ["CommandPlant", "MujocoPlant", "Plant", "SimulatedPlant", "Unmodeled",
           "default_model_path", "load_run", "planar_arm_from_mjcf", "servo_gains"]
