"""Forcing functions and target paths: multisines, shaped white noise, lateral target paths.

Pure numpy/scipy, SI units (rad, m, s).  The co-simulation wraps these in components.
"""

from fmu_driver.forcing.iso3888 import DoubleLaneChange, Gate, iso3888_1
from fmu_driver.forcing.multisine import DATA_DIR, Multisine, zaal2009a
from fmu_driver.forcing.noise import ShapedNoise
from fmu_driver.forcing.paths import LateralPath, StraightPath, TargetPath, WaypointPath

__all__ = [
    "DATA_DIR",
    "DoubleLaneChange",
    "Gate",
    "LateralPath",
    "Multisine",
    "ShapedNoise",
    "StraightPath",
    "TargetPath",
    "WaypointPath",
    "iso3888_1",
    "zaal2009a",
]
