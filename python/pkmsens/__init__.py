"""pkmsens: sensitivity and tolerance analysis of Delta-linear parallel kinematic machines.

>>> import pkmsens
>>> m = pkmsens.Orthoglide()
>>> C = m.linkage_sensitivity(m.Q2)  # (3, 18), columns pkmsens.LINKAGE_PARAMETERS

Lengths are millimetres and angles radians throughout.
"""

import logging as _logging

from . import _core, priors, specification
from ._calibration import CalibrationFit, Identifiability
from ._compare import Comparison, compare
from ._cpp import get_cmake_dir, get_include, get_prefix
from ._labels import MU_LABELS, NU_LABELS
from ._least_squares import NUISANCE_PARAMETERS, CalibrationDesign, CalibrationWarning
from ._machine import DvmResult, InclinedDelta, LinearDelta, Machine, Orthoglide, Triaglide, UraneSX, machine
from ._mc_result import MonteCarloResult
from ._plugin import load_machine, plugin_cache_dir
from ._real_machine import RealMachine
from ._stiffness import Deflection, ErrorBudget, StiffnessIndices
from ._synthesis import Allocation, AllocationCheck, AllocationWarning, Baseline, Contributions
from ._tolerance import Tolerances, UnitsWarning, WorstCase
from ._workspace import WorstPose
from .measurements import Measurements
from .sobol import SobolIndices, sobol_indices
from .specification import Specification, SpecificationCheck

__version__ = _core.__version__

# The core's errors (C++ pkmsens::UnreachablePose, SingularPose, NotConverged), subclasses of
# ValueError: `except ValueError` catches every one, `except pkmsens.NotConvergedError` only that.
UnreachablePoseError = _core.UnreachablePoseError
SingularPoseError = _core.SingularPoseError
NotConvergedError = _core.NotConvergedError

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
    "UraneSX",
    "Triaglide",
    "InclinedDelta",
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
    "SobolIndices",
    "sobol_indices",
    "Deflection",
    "StiffnessIndices",
    "ErrorBudget",
    "LINKAGE_PARAMETERS",
    "RAW_PARAMETERS",
    "POSITION_PARAMETERS",
    "ORIENTATION_PARAMETERS",
    "M33",
    "M18",
    "machines",
    "machine",
    "load_machine",
    "plugin_cache_dir",
    "MU_LABELS",
    "NU_LABELS",
    "Measurements",
    "RealMachine",
    "Identifiability",
    "CalibrationDesign",
    "CalibrationFit",
    "NUISANCE_PARAMETERS",
    "CalibrationWarning",
    "AllocationWarning",
    "UnitsWarning",
    "priors",
    "UnreachablePoseError",
    "SingularPoseError",
    "NotConvergedError",
    "get_prefix",
    "get_include",
    "get_cmake_dir",
    "specification",
    "compare",
    "Comparison",
]


def machines() -> list[dict]:
    """Information on every available machine: the built-in (generated) ones, then those loaded
    at runtime (``load_machine``).

    Returns
    -------
    list of dict
        One per machine: name, class_name, description, dimensions (name, default, derived, doc;
        mm), workspace (type, lo, hi, radius; mm) and points (name -> (3,) mm).

    Examples
    --------
    >>> import pkmsens
    >>> [m["name"] for m in pkmsens.machines()]
    ['inclined_delta', 'linear_delta', 'orthoglide', 'triaglide', 'urane_sx']
    """
    return _core.machines()
