"""
pkmsens C++ core (private; use the pkmsens package)
"""

from __future__ import annotations

import collections.abc
import typing

import numpy
import numpy.typing

__all__: list[str] = [
    "CALIBRATION_PARAMETERS",
    "LINKAGE_PARAMETERS",
    "M18",
    "M33",
    "MAX_TOLERANCE",
    "Machine",
    "MonteCarloResult",
    "NUM_NUISANCE",
    "NormStats",
    "NotConvergedError",
    "ORIENTATION_PARAMETERS",
    "POSITION_PARAMETERS",
    "RAW_PARAMETERS",
    "RealMachine",
    "SingularPoseError",
    "Tolerances",
    "UnreachablePoseError",
    "calibration_residuals",
    "calibration_scale",
    "deflection",
    "drawing_names",
    "elastic_defaults",
    "elastic_model",
    "gchisq_cdf_batch",
    "gchisq_cdf_gradient_batch",
    "gchisq_quantile_batch",
    "identifiability",
    "joint_both_fail_rule",
    "joint_probability_batch",
    "joint_rule_count",
    "leg_stiffness",
    "leg_turned",
    "load_plugin",
    "loaded_machines",
    "machines",
    "monte_carlo",
    "monte_carlo_batch",
    "observability",
    "parameter_count",
    "parameter_is_angle",
    "plugin_kit_hash",
    "plugins_supported",
    "probabilities",
    "probability",
    "stiffness",
    "worst_case",
]

class UnreachablePoseError(ValueError):
    """
    A pose out of reach of the machine (inverse kinematics has no real solution).
    """

class SingularPoseError(ValueError):
    """
    A matrix that must be inverted is singular (or too badly conditioned) at this pose.
    """

class NotConvergedError(ValueError):
    """
    An iteration (Newton's method on the exact model) did not converge.
    """

class Tolerances:
    @staticmethod
    def by_kind(
        length: typing.SupportsFloat | typing.SupportsIndex,
        angle: typing.SupportsFloat | typing.SupportsIndex,
        distribution: str,
        k_sigma: typing.SupportsFloat | typing.SupportsIndex,
        parameters: str,
        stream: typing.SupportsInt | typing.SupportsIndex = 1,
    ) -> Tolerances: ...
    def __init__(
        self,
        parameters: str,
        values: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
        distribution: str,
        k_sigma: typing.SupportsFloat | typing.SupportsIndex,
        stream: typing.SupportsInt | typing.SupportsIndex = 1,
    ) -> None: ...
    @property
    def distribution(self) -> str: ...
    @property
    def k_sigma(self) -> float: ...
    @property
    def parameters(self) -> str: ...
    @property
    def stream(self) -> int: ...
    @property
    def values(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]: ...

class Machine:
    def __init__(
        self, name: str, dims: collections.abc.Mapping[str, typing.SupportsFloat | typing.SupportsIndex]
    ) -> None: ...
    def dvm(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> dict: ...
    def forward_kinematics(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def inverse_kinematics(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def linkage_sensitivity(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def mu(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def nu(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def nu_small_angle(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def pose_error(
        self,
        arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
        arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    ) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]: ...
    def raw_jacobian(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def velocity_transmission_factors(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    @property
    def dims(self) -> dict: ...
    @property
    def info(self) -> dict: ...
    @property
    def leg_frames(self) -> list[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]]: ...
    @property
    def leg_vectors(self) -> dict: ...
    @property
    def name(self) -> str: ...
    @property
    def points(self) -> dict: ...
    @property
    def workspace(self) -> dict: ...

class NormStats:
    def quantile(self, q: typing.SupportsFloat | typing.SupportsIndex) -> float: ...
    @property
    def count_le(self) -> int: ...
    @property
    def fine_bins(self) -> int: ...
    @property
    def hist_density(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]: ...
    @property
    def hist_edges(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]: ...
    @property
    def max(self) -> float: ...
    @property
    def mean(self) -> float: ...
    @property
    def min(self) -> float: ...
    @property
    def n_ok(self) -> int: ...
    @property
    def overflow(self) -> int: ...
    @property
    def p(self) -> float: ...
    @property
    def range(self) -> float: ...
    @property
    def scale_exp(self) -> int: ...
    @property
    def se(self) -> float: ...
    @property
    def std(self) -> float: ...
    @property
    def threshold(self) -> float: ...

class MonteCarloResult:
    @property
    def cancelled(self) -> bool: ...
    @property
    def failed_indices(self) -> list[int]: ...
    @property
    def first_sample(self) -> int: ...
    @property
    def n(self) -> int: ...
    @property
    def n_failed(self) -> int: ...
    @property
    def n_ok(self) -> int: ...
    @property
    def orientation(self) -> NormStats: ...
    @property
    def p_orientation(self) -> float: ...
    @property
    def p_position(self) -> float: ...
    @property
    def position(self) -> NormStats: ...
    @property
    def samples(self) -> numpy.typing.NDArray[numpy.float64]: ...
    @property
    def se_orientation(self) -> float: ...
    @property
    def se_position(self) -> float: ...
    @property
    def state(self) -> tuple: ...
    @property
    def threads(self) -> int: ...
    @property
    def working_bytes(self) -> int: ...

class RealMachine:
    def __init__(
        self, nominal: Machine, errors: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"]
    ) -> None: ...
    def inverse_kinematics(
        self,
        p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
        tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-10,
        max_iterations: typing.SupportsInt | typing.SupportsIndex = 20,
    ) -> numpy.typing.NDArray[numpy.float64]: ...
    def jacobian(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]: ...
    def pose(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]
    ) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]: ...
    @property
    def errors(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]: ...

def calibration_residuals(
    machine: RealMachine,
    kind: typing.Annotated[numpy.typing.ArrayLike, numpy.int32],
    rho: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    rho_b: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    value: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    sigma: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    sigma_angle: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    nuisance: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    jacobian: bool,
) -> tuple: ...
def calibration_scale(machine: Machine) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    The scale of each of the 69 calibration parameters: 1 for a length (mm), 1 / L for an angle (rad).
    """

def deflection(
    machine: Machine,
    p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    wrench: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    elastic: typing.Any = None,
    nonlinear: bool = False,
    steps: int = 4,
    max_refinements: int = 8,
    tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-07,
) -> dict:
    """
    Deflections under wrenches at N poses (docs/math.md#stiffness).
    """

def drawing_names(machine: str) -> list:
    """
    Per raw error of a built-in machine (raw_parameters() order): {label, physical, leg, name, feature, datum, unit}.
    """

def elastic_defaults(name: str) -> typing.Any:
    """
    The default elastic data of a machine (from its machine file), or None.
    """

def elastic_model(elastic: dict) -> dict:
    """
    The elastic data validated and completed (raises ValueError naming the key).
    """

def gchisq_cdf_batch(
    weights: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    x: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
) -> numpy.typing.NDArray[numpy.float64]:
    """
    P(sum_k w_k Z_k^2 <= x) for each row of weights (N, m) and x (N,).
    """

def gchisq_cdf_gradient_batch(
    weights: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    x: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
) -> tuple[
    numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]
]:
    """
    (cdf (N,), d cdf / d weights (N, m), d cdf / d x (N,)) by central differences.
    """

def gchisq_quantile_batch(
    weights: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
) -> numpy.typing.NDArray[numpy.float64]:
    """
    x with P(sum_k w_k Z_k^2 <= x) = q, per row of weights (N, m).
    """

def identifiability(
    K: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, n]"],
    columns: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex],
    scale: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    rtol: typing.SupportsFloat | typing.SupportsIndex = 1e-08,
) -> dict:
    """
    What the measurements behind the identification Jacobian K (rows x 69) can tell apart (pkmsens/calibration.hpp): rank, singular values, base parameters, the null space, the combinations in words, the base parameters' covariance.
    """

def joint_both_fail_rule(
    S: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], rule: typing.SupportsInt | typing.SupportsIndex
) -> float:
    """
    P(both fail) of the scaled covariance S (6, 6) by one rule (tests).
    """

def joint_probability_batch(
    maps: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    variances: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    eps_p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    eps_o: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    marginals: typing.Any = None,
    tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-06,
) -> dict:
    """
    P(|dp| <= eps_p and |dtheta| <= eps_o) per pose for maps (N, 6, K), variances (K,), eps_p, eps_o (N,); marginals: None or (P_position, P_orientation) (N,) each. A dict of (N,) arrays: joint, position, orientation, both_fail, change, converged.
    """

def leg_stiffness(
    machine: Machine, p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], elastic: typing.Any = None
) -> numpy.typing.NDArray[numpy.float64]:
    """
    Each leg's stiffness at the tool point (N, 3, 6, 6).
    """

def leg_turned(machine: str, leg: typing.SupportsInt | typing.SupportsIndex) -> bool:
    """
    Whether leg (1..3) of a built-in machine has its frame turned 180 deg about its guide.
    """

def load_plugin(path: str) -> str:
    """
    Loads a machine plugin (python -m derive --plugin) once per process; returns its machine's name.
    """

def loaded_machines() -> list:
    """
    Names of the machines loaded at runtime, in load order.
    """

def machines() -> list:
    """
    Information on every generated machine.
    """

def monte_carlo(
    machine: Machine,
    p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"],
    values: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    distribution: str,
    k_sigma: typing.SupportsFloat | typing.SupportsIndex,
    parameters: str,
    model: str,
    n: int,
    seed: int,
    threads: int,
    position: typing.SupportsFloat | typing.SupportsIndex | None,
    orientation: typing.SupportsFloat | typing.SupportsIndex | None,
    bins: int,
    keep_samples: bool,
    progress: collections.abc.Callable[[int, int], None] | None,
    gaussian_shortcut: bool,
    histogram_range: typing.Annotated[
        collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(2)"
    ]
    | None = None,
    first_sample: int = 0,
    stream: int = 0,
) -> MonteCarloResult: ...
def monte_carlo_batch(
    machine: Machine,
    P: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]", "flags.c_contiguous"],
    values: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    distribution: str,
    k_sigma: typing.SupportsFloat | typing.SupportsIndex,
    parameters: str,
    model: str,
    n: int,
    seed: int,
    threads: int,
    position: typing.SupportsFloat | typing.SupportsIndex | None,
    orientation: typing.SupportsFloat | typing.SupportsIndex | None,
    bins: int,
    keep_samples: bool,
    progress: collections.abc.Callable[[int, int], None] | None,
    gaussian_shortcut: bool,
    histogram_range: typing.Annotated[
        collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(2)"
    ]
    | None = None,
    first_sample: int = 0,
    stream: int = 0,
) -> list:
    """
    The Monte Carlo at every row of P (N x 3) in one call: [k] is the state of P[k] (MonteCarloResult.state).
    """

def observability(
    singular_values: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    rows: typing.SupportsInt | typing.SupportsIndex,
) -> dict:
    """
    The observability indices O1-O5 of the nonzero singular values (descending) of a Jacobian with `rows` rows.
    """

def parameter_count(parameters: str) -> int: ...
def parameter_is_angle(parameters: str) -> list[bool]:
    """
    Per parameter of the set ('raw': RAW_PARAMETERS, 'paper': POSITION_PARAMETERS): whether it is an angle (rad) rather than a length (mm).
    """

def plugin_kit_hash() -> str:
    """
    SHA-256 of the plugin kit this core was built with.
    """

def plugins_supported() -> bool:
    """
    Whether this build can load machine plugins.
    """

def probabilities(
    machine: Machine,
    p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    values: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    distribution: str,
    k_sigma: typing.SupportsFloat | typing.SupportsIndex,
    parameters: str,
    positions: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    orientations: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]: ...
def probability(
    arg0: Machine,
    arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    arg2: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    arg3: str,
    arg4: typing.SupportsFloat | typing.SupportsIndex,
    arg5: str,
    arg6: typing.SupportsFloat | typing.SupportsIndex,
    arg7: typing.SupportsFloat | typing.SupportsIndex,
) -> numpy.typing.NDArray[numpy.float64]: ...
def stiffness(
    machine: Machine, p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], elastic: typing.Any = None
) -> numpy.typing.NDArray[numpy.float64]:
    """
    Cartesian stiffness matrices (N, 6, 6) at N poses (docs/math.md#stiffness).
    """

def worst_case(
    arg0: Machine,
    arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64],
    arg2: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"],
    arg3: str,
    arg4: typing.SupportsFloat | typing.SupportsIndex,
    arg5: str,
) -> dict: ...

CALIBRATION_PARAMETERS: list = [
    "dax1",
    "day1",
    "daz1",
    "drho1",
    "dthAx1",
    "dthAy1",
    "dthAz1",
    "db1",
    "dthBx1",
    "dthBy1",
    "dthBz1",
    "dL11",
    "dL21",
    "dc1",
    "dthCx1",
    "dthCy1",
    "dthCz1",
    "dCx1",
    "dCy1",
    "dCz1",
    "dax2",
    "day2",
    "daz2",
    "drho2",
    "dthAx2",
    "dthAy2",
    "dthAz2",
    "db2",
    "dthBx2",
    "dthBy2",
    "dthBz2",
    "dL12",
    "dL22",
    "dc2",
    "dthCx2",
    "dthCy2",
    "dthCz2",
    "dCx2",
    "dCy2",
    "dCz2",
    "dax3",
    "day3",
    "daz3",
    "drho3",
    "dthAx3",
    "dthAy3",
    "dthAz3",
    "db3",
    "dthBx3",
    "dthBy3",
    "dthBz3",
    "dL13",
    "dL23",
    "dc3",
    "dthCx3",
    "dthCy3",
    "dthCz3",
    "dCx3",
    "dCy3",
    "dCz3",
    "frame_tx",
    "frame_ty",
    "frame_tz",
    "frame_rx",
    "frame_ry",
    "frame_rz",
    "bed_z0",
    "bed_tilt_x",
    "bed_tilt_y",
]
LINKAGE_PARAMETERS: list = [
    "a1",
    "h1",
    "k1",
    "rho1",
    "L1",
    "r1",
    "a2",
    "h2",
    "k2",
    "rho2",
    "L2",
    "r2",
    "a3",
    "h3",
    "k3",
    "rho3",
    "L3",
    "r3",
]
M18: numpy.ndarray
M33: numpy.ndarray
MAX_TOLERANCE: float = 1000000.0
NUM_NUISANCE: int = 9
ORIENTATION_PARAMETERS: list = [
    "dl1",
    "dm1",
    "dthAx1",
    "dthAy1",
    "dgx1",
    "dgy1",
    "dl2",
    "dm2",
    "dthAx2",
    "dthAy2",
    "dgx2",
    "dgy2",
    "dl3",
    "dm3",
    "dthAx3",
    "dthAy3",
    "dgx3",
    "dgy3",
]
POSITION_PARAMETERS: list = [
    "dL1",
    "dex1",
    "dey1",
    "dez1",
    "dthAx1",
    "dthAy1",
    "dthAz1",
    "dl1",
    "dm1",
    "dgx1",
    "dgy1",
    "dL2",
    "dex2",
    "dey2",
    "dez2",
    "dthAx2",
    "dthAy2",
    "dthAz2",
    "dl2",
    "dm2",
    "dgx2",
    "dgy2",
    "dL3",
    "dex3",
    "dey3",
    "dez3",
    "dthAx3",
    "dthAy3",
    "dthAz3",
    "dl3",
    "dm3",
    "dgx3",
    "dgy3",
]
RAW_PARAMETERS: list = [
    "dax1",
    "day1",
    "daz1",
    "drho1",
    "dthAx1",
    "dthAy1",
    "dthAz1",
    "db1",
    "dthBx1",
    "dthBy1",
    "dthBz1",
    "dL11",
    "dL21",
    "dc1",
    "dthCx1",
    "dthCy1",
    "dthCz1",
    "dCx1",
    "dCy1",
    "dCz1",
    "dax2",
    "day2",
    "daz2",
    "drho2",
    "dthAx2",
    "dthAy2",
    "dthAz2",
    "db2",
    "dthBx2",
    "dthBy2",
    "dthBz2",
    "dL12",
    "dL22",
    "dc2",
    "dthCx2",
    "dthCy2",
    "dthCz2",
    "dCx2",
    "dCy2",
    "dCz2",
    "dax3",
    "day3",
    "daz3",
    "drho3",
    "dthAx3",
    "dthAy3",
    "dthAz3",
    "db3",
    "dthBx3",
    "dthBy3",
    "dthBz3",
    "dL13",
    "dL23",
    "dc3",
    "dthCx3",
    "dthCy3",
    "dthCz3",
    "dCx3",
    "dCy3",
    "dCz3",
]
__version__: str = "0.1.0"
joint_rule_count: int = 9
