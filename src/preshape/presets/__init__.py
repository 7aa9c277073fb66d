"""Ready-made robots, paths and controller models: the paper's two arms and a generic one.

* :mod:`~preshape.presets.dda`: the UCLA Direct Drive Arm, its friction and paths
  (Shiller & Chang 1995, sec. 5.1-5.5);
* :mod:`~preshape.presets.adept`: the AdeptOne, its line and the two models of its unknown
  controller (sec. 5.6);
* :mod:`~preshape.presets.generic`: a generic planar two-link arm.

Every number, with its source or assumption, is in ``docs/robots.md``.
"""

from .adept import (
    ADEPT_L1,
    ADEPT_L2,
    ADEPT_M1,
    ADEPT_M2,
    ADEPT_PATH_ENDS,
    ADEPT_ROTOR,
    ADEPT_TAU_MAX,
    adept_controller,
    adept_one,
    adept_path,
    adept_path_b,
    adept_stiff_controller,
)
from .dda import (
    DDA_COUNTS_PER_REV,
    DDA_CURRENT_LAG,
    DDA_DELAY,
    DDA_MASS_SCALE,
    DDA_PATH_B_POINTS,
    DDA_PATH_POINTS,
    DDA_TAU_PLAN,
    DDA_TAU_REAL,
    dda,
    dda_friction,
    dda_links,
    dda_path,
    dda_path_b,
    dda_drive,
    dda_plant,
)
from .generic import two_link_arm

__all__ = ["ADEPT_L1", "ADEPT_L2", "ADEPT_M1", "ADEPT_M2", "ADEPT_PATH_ENDS", "ADEPT_ROTOR",
           "ADEPT_TAU_MAX", "DDA_COUNTS_PER_REV", "DDA_CURRENT_LAG", "DDA_DELAY", "DDA_MASS_SCALE",
           "DDA_PATH_B_POINTS", "DDA_PATH_POINTS", "DDA_TAU_PLAN", "DDA_TAU_REAL",
           "adept_controller", "adept_one", "adept_path", "adept_path_b",
           "adept_stiff_controller", "dda", "dda_friction", "dda_links", "dda_path", "dda_path_b",
           "dda_drive", "dda_plant", "two_link_arm"]
