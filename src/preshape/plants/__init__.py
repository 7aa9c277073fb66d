"""Plants: a robot under its own feedback controller (simulated, MuJoCo, or real)."""

from .command import CommandPlant, load_run
from .industrial import IndustrialController, adept_controller, adept_stiff_controller
from .simulated import SimulatedPlant, Unmodeled

__all__ = ["SimulatedPlant", "Unmodeled", "IndustrialController", "adept_controller",
           "adept_stiff_controller", "CommandPlant", "load_run", "MujocoPlant",
           "planar_arm_from_mjcf", "servo_gains", "default_model_path"]

# MuJoCo is an optional extra: its names load on first use (mujoco itself is imported
# only when a MujocoPlant is built).
_MUJOCO_NAMES = ("MujocoPlant", "planar_arm_from_mjcf", "servo_gains", "default_model_path")


def __getattr__(name):
    if name == "planar_arm_from_mjcf":
        from .mujoco_arm import planar_arm_from_mjcf

        return planar_arm_from_mjcf
    if name in _MUJOCO_NAMES:
        from . import mujoco_plant

        return getattr(mujoco_plant, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
