"""pkmsens: sensitivity and tolerance analysis of Delta-linear parallel kinematic machines.

>>> import pkmsens
>>> m = pkmsens.Orthoglide()
>>> C = m.linkage_sensitivity(m.Q2)  # (3, 18), columns pkmsens.LINKAGE_PARAMETERS

Lengths are millimetres and angles radians throughout.
"""

import logging as _logging

from . import _core, priors, specification
from ._calibration import NUISANCE_PARAMETERS, CalibrationDesign, CalibrationFit, CalibrationWarning, Identifiability
from ._labels import MU_LABELS, NU_LABELS
from ._machine import DvmResult, LinearDelta, Machine, Orthoglide, machine
from ._real_machine import RealMachine
from ._synthesis import Allocation, AllocationCheck, Baseline, Contributions
from ._tolerance import MonteCarloResult, Tolerances, WorstCase
from ._workspace import WorstPose
from .measurements import Measurements
from .specification import Specification, SpecificationCheck

__version__ = _core.__version__

# The library logs to the "pkmsens" logger and never configures logging itself.
_logging.getLogger("pkmsens").addHandler(_logging.NullHandler())

LINKAGE_PARAMETERS: tuple = tuple(_core.LINKAGE_PARAMETERS)
RAW_PARAMETERS: tuple = tuple(_core.RAW_PARAMETERS)
POSITION_PARAMETERS: tuple = tuple(_core.POSITION_PARAMETERS)
ORIENTATION_PARAMETERS: tuple = tuple(_core.ORIENTATION_PARAMETERS)
M33 = _core.M33
M18 = _core.M18
M33.setflags(write=False)
M18.setflags(write=False)

__all__ = [
    "Machine",
    "Orthoglide",
    "LinearDelta",
    "Tolerances",
    "WorstCase",
    "MonteCarloResult",
    "DvmResult",
    "Allocation",
    "AllocationCheck",
    "Baseline",
    "Contributions",
    "Specification",
    "SpecificationCheck",
    "WorstPose",
    "LINKAGE_PARAMETERS",
    "RAW_PARAMETERS",
    "POSITION_PARAMETERS",
    "ORIENTATION_PARAMETERS",
    "M33",
    "M18",
    "machines",
    "machine",
    "MU_LABELS",
    "NU_LABELS",
    "Measurements",
    "RealMachine",
    "Identifiability",
    "CalibrationDesign",
    "CalibrationFit",
    "NUISANCE_PARAMETERS",
    "CalibrationWarning",
    "priors",
    "specification",
]


def machines() -> list[dict]:
    """Information on every available machine (name, class, dimensions, workspace, points)."""
    return _core.machines()
