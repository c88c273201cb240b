"""Type stubs of the private pybind11 module pkmsens._core (use the pkmsens package)."""
from typing import Callable, Optional

import numpy as np
import numpy.typing as npt

__version__: str
LINKAGE_PARAMETERS: list[str]
RAW_PARAMETERS: list[str]
POSITION_PARAMETERS: list[str]
ORIENTATION_PARAMETERS: list[str]
M33: npt.NDArray[np.float64]  # (33, 60)
M18: npt.NDArray[np.float64]  # (18, 60)

Poses = npt.NDArray[np.float64]  # (N, 3), C-contiguous float64

def machines() -> list[dict]: ...

class Machine:
    def __init__(self, name: str, dims: dict[str, float]) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def info(self) -> dict: ...
    @property
    def dims(self) -> dict[str, float]: ...
    @property
    def leg_frames(self) -> list[npt.NDArray[np.float64]]: ...
    def inverse_kinematics(self, p: Poses) -> npt.NDArray[np.float64]: ...  # (N, 3)
    def forward_kinematics(self, rho: Poses) -> npt.NDArray[np.float64]: ...  # (N, 3)
    def velocity_transmission_factors(self, p: Poses) -> npt.NDArray[np.float64]: ...  # (N, 3)
    def linkage_sensitivity(self, p: Poses) -> npt.NDArray[np.float64]: ...  # (N, 3, 18)
    def raw_jacobian(self, p: Poses) -> npt.NDArray[np.float64]: ...  # (N, 6, 60)
    def dvm(self, p: Poses) -> dict[str, npt.NDArray[np.float64]]: ...  # J, J_theta, J_pp, J_ptheta, J_raw, J_theta_raw
    def mu(self, p: Poses) -> npt.NDArray[np.float64]: ...  # (N, 11)
    def nu(self, p: Poses) -> npt.NDArray[np.float64]: ...  # (N, 6)
    def nu_small_angle(self, p: Poses) -> npt.NDArray[np.float64]: ...  # (N, 6)
    def pose_error(self, p: Poses, errors: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

class NormStats:
    mean: float
    std: float
    min: float
    max: float
    count_le: int
    threshold: float
    p: float
    se: float
    hist_edges: npt.NDArray[np.float64]
    hist_density: npt.NDArray[np.float64]
    overflow: int
    n_ok: int
    range: float
    fine_counts: list[int]
    fine_counts_array: npt.NDArray[np.uint64]
    sum_bytes: bytes  # exact sum of the norms, little-endian units of 2**-1074
    sum_squares_bytes: bytes
    def quantile(self, q: float) -> float: ...

class MonteCarloResult:
    first_sample: int
    n: int
    n_ok: int
    n_failed: int
    failed_indices: list[int]
    position: NormStats
    orientation: NormStats
    samples: npt.NDArray[np.float64]  # (n, 6) when kept, else (0, 0)
    cancelled: bool
    threads: int
    working_bytes: int
    @property
    def p_position(self) -> float: ...
    @property
    def p_orientation(self) -> float: ...
    @property
    def se_position(self) -> float: ...
    @property
    def se_orientation(self) -> float: ...

def worst_case(machine: Machine, p: Poses, values: npt.NDArray[np.float64], distribution: str, k_sigma: float,
               parameters: str) -> dict[str, npt.NDArray[np.float64]]: ...
def probability(machine: Machine, p: Poses, values: npt.NDArray[np.float64], distribution: str, k_sigma: float,
                parameters: str, position: float, orientation: float) -> npt.NDArray[np.float64]: ...  # (N, 2)
def monte_carlo(machine: Machine, p: npt.NDArray[np.float64], values: npt.NDArray[np.float64], distribution: str,
                k_sigma: float, parameters: str, model: str, n: int, seed: int, threads: int, position: float,
                orientation: float, bins: int, keep_samples: bool,
                progress: Optional[Callable[[int, int], None]], gaussian_shortcut: bool,
                position_range: float = 0.0, orientation_range: float = 0.0, first_sample: int = 0) -> MonteCarloResult: ...
