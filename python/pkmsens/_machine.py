"""The machines: a pure-Python face over the C++ core (pkmsens._core)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from . import (
    _calibration,
    _core,
    _error_map,
    _labels,
    _registry,
    _stiffness,
    _synthesis,
    _tolerance_analysis,
    _workspace,
    _worst_pose,
    specification,
)
from . import _validate as v
from ._calibration import CalibrationDesign, CalibrationFit, Identifiability
from ._mc_result import MonteCarloResult
from ._real_machine import RealMachine
from ._result import Result
from ._stiffness import MACHINING_WRENCH, Deflection, ErrorBudget, StiffnessIndices
from ._synthesis import Allocation, Contributions
from ._tolerance import Tolerances, WorstCase, _warn_large_angles
from ._tolerance_analysis import MACHINE_DEFAULT, Threshold
from ._typing import Array, Array1, Array2, Array3, BoolArray1, Point, Pose, PoseBatch, PoseGrid, Poses, SeedLike
from ._workspace import WorstPose
from .measurements import Measurements

# Column labels of the DVM matrices (rows: p_x, p_y, p_z for position maps, theta_x, theta_y,
# theta_z for orientation maps); J_pp acts on (dL, de, dthA) of each leg.
_DVM_COLUMNS = {
    "J": tuple(_core.POSITION_PARAMETERS),
    "J_theta": tuple(_core.ORIENTATION_PARAMETERS),
    "J_pp": tuple(s for i, s in enumerate(_core.POSITION_PARAMETERS) if i % 11 < 7),
    "J_ptheta": tuple(_core.ORIENTATION_PARAMETERS),
    "J_raw": tuple(_core.RAW_PARAMETERS),
    "J_theta_raw": tuple(_core.RAW_PARAMETERS),
}


@dataclass(frozen=True, eq=False, repr=False)
class DvmResult(Result):
    """Differential vector method at a pose (docs/math.md#closed-forms); a batch adds a leading N axis.

    J (3, 33): delta p = J eps_q (closed form); J_theta (3, 18): delta theta = J_tt eps_theta;
    J_pp (3, 21) = F^-1 G; J_ptheta (3, 18) = F^-1 H J_tt; J_raw, J_theta_raw (3, 60): the
    same maps on the 60 raw errors, from the generated linearisation of the exact model.
    """

    _UNITS = {
        "J": "mm per mm or rad",
        "J_theta": "rad per mm or rad",
        "J_pp": "mm per mm or rad",
        "J_ptheta": "mm per mm or rad",
        "J_raw": "mm per mm or rad",
        "J_theta_raw": "rad per mm or rad",
    }

    J: np.ndarray
    J_theta: np.ndarray
    J_pp: np.ndarray
    J_ptheta: np.ndarray
    J_raw: np.ndarray
    J_theta_raw: np.ndarray

    def to_dataframe(self, matrix: str = "J_raw") -> Any:
        """One of the matrices with labelled rows and parameter columns (needs pandas).

        Parameters
        ----------
        matrix : {"J", "J_theta", "J_pp", "J_ptheta", "J_raw", "J_theta_raw"}, optional
            The matrix; rows p_x.. (position maps) or theta_x.. (orientation maps).

        Returns
        -------
        pandas.DataFrame
            A batch has a (pose, output) index.

        Raises
        ------
        ValueError
            An unknown matrix name.
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.dvm(m.Q2).to_dataframe("J").shape
        (3, 33)
        """
        v.choice(matrix, "matrix", tuple(_DVM_COLUMNS))
        pd = _labels.pandas()
        a = np.asarray(getattr(self, matrix))
        rows = _labels.ORIENTATION_ROWS if matrix in ("J_theta", "J_theta_raw") else _labels.POSITION_ROWS
        if a.ndim == 2:
            index = pd.Index(rows, name="output")
        else:
            index = pd.MultiIndex.from_product([range(a.shape[0]), rows], names=["pose", "output"])
        return pd.DataFrame(
            a.reshape(-1, a.shape[-1]), index=index, columns=pd.Index(_DVM_COLUMNS[matrix], name="parameter")
        )


# Machines loaded at runtime (pkmsens.load_machine, _plugin.py): name -> (file bytes, file name),
# and the function that rebuilds one from them when unpickled (set by _plugin.py).
_RUNTIME_REBUILD = None


class Machine:
    """A 3-DOF Delta-linear machine with given dimensions (mm).

    The base class of ``Orthoglide``, ``LinearDelta`` and the machines ``pkmsens.machine(name)``
    builds; not instantiated itself. Every pose argument accepts one pose (3,) or a batch (N, 3): a
    batch adds a leading N axis to every result and runs in C++ with the GIL released. Lengths are
    mm, angles rad. The dimensions (``m.L``) and named points (``m.Q2``) are attributes.

    Its analysis methods forward to the feature modules (docs/architecture.md#import-layers):
    tolerance analysis (``worst_case``, ``probability``, ``monte_carlo``), tolerance synthesis
    (``allocate_tolerances``, ``contributions``, ``quantile``), the workspace (``workspace_grid``,
    ``contains``, ``worst_pose``), calibration (``with_errors``, ``identify``, ``identifiability``,
    ``design_calibration``, ``design_measurements``, ``calibration_grid``) and stiffness.

    Parameters
    ----------
    **dims : float or None
        Dimensions by name (mm); the machine's defaults for the others. A derived dimension may be
        None (its default rule).

    Raises
    ------
    TypeError
        For the base class itself, or an unknown dimension name.
    ValueError
        For a dimension value the core refuses (non-finite, not positive...).

    Examples
    --------
    >>> import pkmsens
    >>> m = pkmsens.Orthoglide()
    >>> m.name, m.L
    ('orthoglide', 310.58)
    """

    _machine_name: str = ""
    #: (position mm, orientation rad): the accuracy requirement that ``probability`` and
    #: ``monte_carlo`` use when their thresholds are left at "machine"; None: no probability
    #: (NaN). Only a machine with a documented requirement has one (the Orthoglide's paper:
    #: 0.3 mm, 0.25 deg); others (None, None).
    default_thresholds: tuple[float | None, float | None] = (None, None)

    def __init__(self, **dims: float | None) -> None:
        infos = {m["name"]: m for m in _core.machines()}
        if self._machine_name not in infos:
            raise TypeError(
                "pkmsens.Machine is the base class: use pkmsens.Orthoglide(), pkmsens.LinearDelta() "
                f"or pkmsens.machine(name) with a name from {', '.join(infos)}"
            )
        info = infos[self._machine_name]
        names = [d["name"] for d in info["dimensions"]]
        given = {}
        for key, value in dims.items():
            if key not in names:
                raise TypeError(f"unknown dimension {key!r} for {info['class_name']}; allowed: {', '.join(names)}")
            allow_none = next(d["derived"] for d in info["dimensions"] if d["name"] == key)
            value = v.real(value, key, allow_none=allow_none)  # the core checks the value
            if value is not None:
                given[key] = value
        self._core = _core.Machine(self._machine_name, given)
        # The workspace and points at these dimensions (a machine file may write them as
        # expressions of the dimensions: Orthoglide(L=500) has a larger cube); pkmsens.machines()
        # keeps the values at the defaults.
        self._info = {**info, "workspace": dict(self._core.workspace), "points": dict(self._core.points)}
        self._dims = self._core.dims
        self._points = {k: np.array(p, dtype=float) for k, p in self._info["points"].items()}

    # ---- description -------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self._info["name"]

    @property
    def dimensions(self) -> dict[str, float]:
        """The dimensions in use (mm), by name."""
        return dict(self._dims)

    @property
    def points(self) -> dict[str, Point]:
        """Named points of the workspace (from the machine file, at these dimensions), (3,) each, mm."""
        return {k: Point(p.copy()) for k, p in self._points.items()}

    @property
    def workspace(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) corners of the workspace's bounding box (a box workspace is exactly that), at
        these dimensions."""
        ws = self._info["workspace"]
        return np.array(ws["lo"], dtype=float), np.array(ws["hi"], dtype=float)

    @property
    def workspace_info(self) -> dict:
        """Type ('box' or 'cylinder'), bounds and radius of the workspace, at these dimensions."""
        return dict(self._info["workspace"])

    @property
    def leg_frames(self) -> np.ndarray:
        """(3, 3, 3): R_i, leg frame to base frame."""
        return np.array(self._core.leg_frames)

    def point(self, name: str) -> Point:
        """The named point ``name`` of the workspace, mm (a copy).

        Parameters
        ----------
        name : str
            One of ``m.points`` (each is also an attribute: ``m.Q2``).

        Returns
        -------
        Point
            (3,) float array, mm.

        Raises
        ------
        ValueError
            For any other name (the message lists the available points).

        Examples
        --------
        >>> import pkmsens
        >>> pkmsens.Orthoglide().point("Q2").tolist()
        [126.79, 126.79, 126.79]
        """
        if not isinstance(name, str) or name not in self._points:
            raise ValueError(f"unknown point {name!r} of {type(self).__name__}; available: {', '.join(self._points)}")
        return Point(self._points[name].copy())

    def __init_subclass__(cls, **kwargs):
        # Dimensions (m.L, mm) and named points (m.Q1, a copy) as real class attributes: a
        # misspelt attribute raises AttributeError, and dir() and the type stubs list them.
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("_machine_name")
        if not name:
            return
        info = {i["name"]: i for i in _core.machines()}.get(name)
        if info is None:
            return
        for d in info["dimensions"]:
            key = d["name"]
            if not hasattr(cls, key):
                setattr(
                    cls, key, property(lambda self, _k=key: self._dims[_k], doc=f"Dimension {key} (mm): {d['doc']}")
                )
        for key in info["points"]:
            if not hasattr(cls, key):
                setattr(
                    cls,
                    key,
                    property(
                        lambda self, _k=key: self._points[_k].copy(), doc=f"Named point {key} of the workspace (3,), mm"
                    ),
                )

    def _plain_dict(self) -> dict:
        """The JSON form (pkmsens._result.plain): the machine's name and dimensions."""
        return {"machine": self.name, "dimensions": self.dimensions}

    def __repr__(self):
        dims = ", ".join(f"{k}={val:g}" for k, val in self._dims.items())
        return f"{type(self).__name__}({dims})"

    # ---- pickling and equality: a machine is its name, dimensions and errors ------------------
    def _errors_state(self):
        errors = getattr(self, "_errors", None)
        return None if errors is None else np.array(errors, dtype=float)

    def __reduce__(self):
        loaded = _registry.RUNTIME_FILES.get(self.name)
        if loaded is not None:  # a machine file loaded at runtime travels as its content
            data, filename = loaded
            return (_RUNTIME_REBUILD, (data, filename, dict(self._dims), self._errors_state()))
        return (_rebuild_machine, (self.name, dict(self._dims), self._errors_state()))

    def __eq__(self, other):
        if not isinstance(other, Machine):
            return NotImplemented
        a, b = self._errors_state(), other._errors_state()
        return (
            type(self).__name__ == type(other).__name__
            and self.name == other.name
            and dict(self._dims) == dict(other._dims)
            and (a is None) == (b is None)
            and (a is None or np.array_equal(a, b))
        )

    def __hash__(self):
        errors = self._errors_state()
        return hash((self.name, tuple(sorted(self._dims.items())), None if errors is None else errors.tobytes()))

    # ---- kinematics ----------------------------------------------------------------------
    @overload
    def forward_kinematics(self, rho: Pose) -> Array1: ...
    @overload
    def forward_kinematics(self, rho: PoseBatch) -> Array2: ...
    @overload
    def forward_kinematics(self, rho: Poses) -> Array: ...
    @v.batched("rho")
    def forward_kinematics(self, rho: Poses) -> Array:
        """Platform position for joint coordinates rho (the machine's working branch).

        Parameters
        ----------
        rho : array_like
            Joint coordinates (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            Positions (3,) or (N, 3), mm.

        Raises
        ------
        ValueError
            A wrong shape, non-finite values, or joint coordinates with no assembly
            (``pkmsens.UnreachablePoseError``, a ValueError).

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.forward_kinematics(m.inverse_kinematics(m.Q2)).round(6).tolist()
        [126.79, 126.79, 126.79]
        """
        return self._core.forward_kinematics(rho)

    @overload
    def inverse_kinematics(self, p: Pose) -> Array1: ...
    @overload
    def inverse_kinematics(self, p: PoseBatch) -> Array2: ...
    @overload
    def inverse_kinematics(self, p: Poses) -> Array: ...
    @v.batched()
    def inverse_kinematics(self, p: Poses) -> Array:
        """Joint coordinates rho of pose p.

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            Joint coordinates (3,) or (N, 3), mm.

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose the legs cannot reach (a ValueError; for a batch, the first such pose is named).
        ValueError
            A wrong shape or non-finite values.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.inverse_kinematics(m.O).round(4).tolist()
        [73.21, 73.21, 73.21]
        """
        return self._core.inverse_kinematics(p)

    @overload
    def velocity_transmission_factors(self, p: Pose) -> Array1: ...
    @overload
    def velocity_transmission_factors(self, p: PoseBatch) -> Array2: ...
    @overload
    def velocity_transmission_factors(self, p: Poses) -> Array: ...
    @v.batched()
    def velocity_transmission_factors(self, p: Poses) -> Array:
        """Singular values of dP/drho, descending (mm/mm): how joint speeds map to platform speeds.

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            (3,) or (N, 3), dimensionless.

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.velocity_transmission_factors(m.O).round(6).tolist()  # isotropic at O
        [1.0, 1.0, 1.0]
        """
        return self._core.velocity_transmission_factors(p)

    # ---- sensitivity -----------------------------------------------------------------------
    @overload
    def linkage_sensitivity(self, p: Pose) -> Array2: ...
    @overload
    def linkage_sensitivity(self, p: PoseBatch) -> Array3: ...
    @overload
    def linkage_sensitivity(self, p: Poses) -> Array: ...
    @v.batched()
    def linkage_sensitivity(self, p: Poses) -> Array:
        """The sensitivity matrix C = -A^-1 B of the linkage method.

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            (3, 18) or (N, 3, 18): mm of platform position per unit of each linkage parameter (columns
            ``pkmsens.LINKAGE_PARAMETERS``).

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.linkage_sensitivity(m.Q2).shape
        (3, 18)
        """
        return self._core.linkage_sensitivity(p)

    @v.batched()
    def dvm(self, p: Poses) -> DvmResult:
        """The differential vector method at a pose (docs/math.md#closed-forms).

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        DvmResult
            J (3, 33), J_theta (3, 18), J_pp, J_ptheta, J_raw and J_theta_raw (3, 60); a batch adds a
            leading N axis.

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.dvm(m.Q2).J_raw.shape
        (3, 60)
        """
        return DvmResult(**self._core.dvm(p))

    @overload
    def raw_jacobian(self, p: Pose) -> Array2: ...
    @overload
    def raw_jacobian(self, p: PoseBatch) -> Array3: ...
    @overload
    def raw_jacobian(self, p: Poses) -> Array: ...
    @v.batched()
    def raw_jacobian(self, p: Poses) -> Array:
        """The first-order map of the 60 raw errors to the pose error, from the generated linearisation.

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            (6, 60) or (N, 6, 60): rows J_raw (mm per mm or rad) then J_theta_raw (rad per mm or rad);
            columns ``pkmsens.RAW_PARAMETERS``.

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.raw_jacobian(m.O).shape
        (6, 60)
        """
        return self._core.raw_jacobian(p)

    @overload
    def mu(self, p: Pose) -> Array1: ...
    @overload
    def mu(self, p: PoseBatch) -> Array2: ...
    @overload
    def mu(self, p: Poses) -> Array: ...
    @v.batched()
    def mu(self, p: Poses) -> Array:
        """Position sensitivity indices mu_k of the 11 position parameters of one leg.

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            (11,) or (N, 11): mm of |dp| per unit error (labels ``pkmsens.MU_LABELS``).

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> round(float(m.mu(m.O)[0]), 4)
        1.7321
        """
        return self._core.mu(p)

    @overload
    def nu(self, p: Pose) -> Array1: ...
    @overload
    def nu(self, p: PoseBatch) -> Array2: ...
    @overload
    def nu(self, p: Poses) -> Array: ...
    @v.batched()
    def nu(self, p: Poses) -> Array:
        """Orientation sensitivity indices nu_r of the 6 orientation parameters of one leg (the paper's Q_r).

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            (6,) or (N, 6): rad per unit error (labels ``pkmsens.NU_LABELS``).

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.nu(m.O).shape
        (6,)
        """
        return self._core.nu(p)

    @overload
    def nu_small_angle(self, p: Pose) -> Array1: ...
    @overload
    def nu_small_angle(self, p: PoseBatch) -> Array2: ...
    @overload
    def nu_small_angle(self, p: Poses) -> Array: ...
    @v.batched()
    def nu_small_angle(self, p: Poses) -> Array:
        """The small-angle form of nu: sqrt(nu_x^2 + nu_y^2 + nu_z^2).

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            (6,) or (N, 6), rad per unit error.

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.nu_small_angle(m.Q2).shape
        (6,)
        """
        return self._core.nu_small_angle(p)

    @overload
    def pose_error(self, p: Pose, errors: npt.ArrayLike) -> tuple[Array1, Array1]: ...
    @overload
    def pose_error(self, p: PoseBatch, errors: npt.ArrayLike) -> tuple[Array2, Array2]: ...
    @overload
    def pose_error(self, p: Poses, errors: npt.ArrayLike) -> tuple[Array, Array]: ...
    @v.batched()
    def pose_error(self, p: Poses, errors: npt.ArrayLike) -> tuple[Array, Array]:
        """The exact pose error for given raw errors, by Newton on the exact closure.

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.
        errors : array_like
            Raw errors (60,) in ``pkmsens.RAW_PARAMETERS`` order (mm and rad), or (N, 60) with a batch
            of poses.

        Returns
        -------
        dp : ndarray
            Position error (3,) or (N, 3), mm.
        theta : ndarray
            Orientation error (rotation vector) (3,) or (N, 3), rad.

        Raises
        ------
        ValueError
            Wrong shapes, non-finite values, an unreachable pose, or a Newton solve that does not
            converge (``pkmsens.NotConvergedError``).

        Warns
        -----
        pkmsens.UnitsWarning
            An angle error above 0.1 rad (degrees by mistake?).

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> dp, theta = m.pose_error(m.O, np.zeros(60))
        >>> float(np.abs(dp).max())
        0.0
        """
        E, _ = v.poses(errors, "errors", width=60)
        _warn_large_angles(E, "errors")
        if E.shape[0] not in (1, p.shape[0]):
            raise ValueError(f"errors must have shape (60,) or ({p.shape[0]}, 60), got {E.shape}")
        dp, theta = self._core.pose_error(p, E)
        return dp, theta

    # ---- tolerance analysis -----------------------------------------------------------------
    @v.batched()
    def worst_case(self, p: Poses, tol: Tolerances) -> WorstCase:
        """The exact worst-case pose error over the tolerance box (docs/math.md#worst-case).

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.
        tol : Tolerances
            The tolerance t_k of every error parameter (only the box |e_k| <= t_k matters here).

        Returns
        -------
        WorstCase
            ``position`` max |dp| (mm) and ``orientation`` max |dtheta| (rad), with the two cheap
            bounds and the maximising error vectors.

        Raises
        ------
        TypeError
            tol is not a Tolerances.
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> round(m.worst_case(m.Q2, pkmsens.Tolerances()).position, 4)
        1.6437
        """
        return _tolerance_analysis.worst_case(self, p, tol)

    @overload
    def probability(
        self, p: Pose, tol: Tolerances, position: Threshold = ..., orientation: Threshold = ...
    ) -> tuple[float, float]: ...
    @overload
    def probability(
        self, p: PoseBatch, tol: Tolerances, position: Threshold = ..., orientation: Threshold = ...
    ) -> tuple[Array1, Array1]: ...
    @overload
    def probability(
        self,
        p: Poses,
        tol: Tolerances,
        position: npt.ArrayLike | Threshold = ...,
        orientation: npt.ArrayLike | Threshold = ...,
    ) -> tuple[Any, Any]: ...
    @overload
    def probability(
        self,
        p: Poses,
        tol: Tolerances,
        position: float | None = ...,
        orientation: float | None = ...,
        *,
        joint: bool,
    ) -> Any: ...
    def probability(
        self,
        p: Poses,
        tol: Tolerances,
        position: npt.ArrayLike | Threshold = MACHINE_DEFAULT,
        orientation: npt.ArrayLike | Threshold = MACHINE_DEFAULT,
        joint: bool = False,
    ) -> Any:
        """Closed-form probabilities that the error norms stay within thresholds, for normal errors on
        the linear model (generalized chi-square CDFs).

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.
        tol : Tolerances
            Tolerances with ``distribution="normal"`` (sigma = t / k_sigma).
        position : float, array_like, None or "machine", optional
            Threshold on |dp|, mm; an array gives one probability per threshold (the result has its
            shape after the pose axis); None: no probability (NaN). Default "machine": the machine's
            ``default_thresholds`` (the Orthoglide's paper: 0.3 mm; none for other machines).
        orientation : float, array_like, None or "machine", optional
            Threshold on |dtheta|, rad; as position (the Orthoglide: 0.25 deg = 0.004363 rad).
        joint : bool, optional
            True: instead the one probability P(|dp| <= position and |dtheta| <= orientation)
            (both thresholds scalars; a float, or (N,) for a batch; docs/math.md#joint-probability).

        Returns
        -------
        tuple
            (P(|dp| <= position), P(|dtheta| <= orientation)): two floats for one pose, two (N,) (or
            (N, *threshold shape)) arrays for a batch.

        Raises
        ------
        ValueError
            Another distribution, a negative or non-finite threshold, an unreachable pose.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> pp, po = m.probability(m.Q2, pkmsens.Tolerances())
        >>> round(pp, 4)
        0.9877
        """
        return _tolerance_analysis.probability(self, p, tol, position, orientation, joint)

    @overload
    def monte_carlo(
        self,
        p: Pose,
        tol: Tolerances,
        n: int = ...,
        seed: SeedLike = ...,
        threads: int = ...,
        model: str = ...,
        position: Threshold = ...,
        orientation: Threshold = ...,
        bins: int = ...,
        keep_samples: bool = ...,
        progress: bool = ...,
        gaussian_shortcut: bool = ...,
        histogram_range: tuple[float, float] | None = ...,
        first_sample: int = ...,
        stream: int | None = ...,
    ) -> MonteCarloResult: ...
    @overload
    def monte_carlo(
        self,
        p: PoseBatch,
        tol: Tolerances,
        n: int = ...,
        seed: SeedLike = ...,
        threads: int = ...,
        model: str = ...,
        position: Threshold = ...,
        orientation: Threshold = ...,
        bins: int = ...,
        keep_samples: bool = ...,
        progress: bool = ...,
        gaussian_shortcut: bool = ...,
        histogram_range: tuple[float, float] | None = ...,
        first_sample: int = ...,
        stream: int | None = ...,
    ) -> list[MonteCarloResult]: ...
    @overload
    def monte_carlo(
        self,
        p: Poses,
        tol: Tolerances,
        n: int = ...,
        seed: SeedLike = ...,
        threads: int = ...,
        model: str = ...,
        position: Threshold = ...,
        orientation: Threshold = ...,
        bins: int = ...,
        keep_samples: bool = ...,
        progress: bool = ...,
        gaussian_shortcut: bool = ...,
        histogram_range: tuple[float, float] | None = ...,
        first_sample: int = ...,
        stream: int | None = ...,
    ) -> MonteCarloResult | list[MonteCarloResult]: ...
    def monte_carlo(
        self,
        p: Poses,
        tol: Tolerances,
        n: int = 1_000_000,
        seed: SeedLike = 0,
        threads: int = 0,
        model: str = "linear",
        position: Threshold = MACHINE_DEFAULT,
        orientation: Threshold = MACHINE_DEFAULT,
        bins: int = 200,
        keep_samples: bool = False,
        progress: bool = False,
        gaussian_shortcut: bool = True,
        histogram_range: tuple[float, float] | None = None,
        first_sample: int = 0,
        stream: int | None = None,
    ) -> MonteCarloResult | list[MonteCarloResult]:
        """Monte Carlo of the pose error at p for errors drawn from tol (streamed in C++).

        Same seed, same results: bit-identical for any thread count, and runs over disjoint
        ``first_sample`` ranges merge (``MonteCarloResult.merge``) to the statistics of one run over
        their union. Ctrl-C stops a run (KeyboardInterrupt).

        Parameters
        ----------
        p : array_like
                One pose (3,) or a batch (N, 3), mm.
        tol : Tolerances
            The error distribution (normal, uniform or truncated normal per parameter).
        n : int, optional
            Samples per pose.
        seed : int, numpy.random.Generator, numpy.random.SeedSequence or None, optional
            The 64-bit stream seed: an int in [0, 2**64) as it is; a Generator: one draw,
            ``int(gen.integers(0, 2**64, dtype=np.uint64))`` (the generator advances by one draw); a
            SeedSequence: ``int(ss.generate_state(1, np.uint64)[0])`` (not consumed); None: fresh
            entropy from the operating system. The seed used is recorded in ``result.seed``: passing it
            back reproduces the run.
        threads : int, optional
            0: the PKMSENS_NUM_THREADS environment variable if set, else the CPUs this process may use.
        model : {"linear", "exact"}, optional
            "linear": J_raw / J_theta_raw (J / J_theta for paper parameters); "exact": a Newton solve
            of the exact closure per sample (raw parameters only).
        position : float, None or "machine", optional
            Threshold on |dp| (mm) for ``p_position``; None: no probability (NaN). Default: the
            machine's ``default_thresholds`` (the Orthoglide's 0.3 mm; none for other machines).
        orientation : float, None or "machine", optional
            Threshold on |dtheta| (rad) for ``p_orientation``; as position.
        bins : int, optional
            Histogram bins.
        keep_samples : bool, optional
            Keep every sample (n, 6) in ``result.samples``.
        progress : bool, optional
            A progress bar (tqdm.auto) when interactive (a terminal or Jupyter) and TQDM_DISABLE unset.
        gaussian_shortcut : bool, optional
            For normal errors on the linear model, draw the exact 6-D Gaussian of the pose error
            instead of 60 errors per sample.
        histogram_range : tuple of float, optional
            (position mm, orientation rad): the histogram ranges [0, .]; default automatic.
        first_sample : int, optional
            Evaluate samples [first_sample, first_sample + n) of the seed's stream.
        stream : {1, 2} or None, optional
            The random stream (docs/math.md#random-stream-2); None: ``tol.stream`` (1 unless set).
            Stream 1 reproduces earlier results bit for bit; stream 2 is faster, with other numbers.

        Returns
        -------
        MonteCarloResult or list of MonteCarloResult
            One result for one pose, a list for a batch.

        Raises
        ------
        TypeError
            An argument of the wrong type (seed a float, tol not a Tolerances...).
        ValueError
            A value the core refuses (n < 1, an unknown model...), an unreachable pose, or every
            sample failing.

        Warns
        -----
        UserWarning
            Some exact-model samples failed (excluded from the statistics; see ``n_failed``).

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> r = m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=10_000, seed=np.random.default_rng(1))
        >>> r == m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=10_000, seed=r.seed)
        True
        >>> r.n, round(r.p_position, 2)
        (10000, 0.99)
        """
        return _tolerance_analysis.monte_carlo(
            self,
            p,
            tol,
            n,
            seed,
            threads,
            model,
            position,
            orientation,
            bins,
            keep_samples,
            progress,
            gaussian_shortcut,
            histogram_range,
            first_sample,
            stream,
        )

    # ---- workspace (_workspace.py) -------------------------------------------

    def workspace_grid(self, n: int = 11) -> PoseGrid:
        """Poses on a grid of the declared workspace, boundary included.

        Box: n points per axis (n^3 poses). Cylinder: n levels in z, each with n rings of radii
        R j / (n - 1) carrying max(1, 6 j) equally spaced points (about uniform density, the rim
        included): n (1 + 3 n (n - 1)) poses.

        Parameters
        ----------
        n : int, optional
            Points per axis (>= 2).

        Returns
        -------
        PoseGrid
            (M, 3) poses, mm.

        Raises
        ------
        ValueError
            n < 2.

        Examples
        --------
        >>> import pkmsens
        >>> pkmsens.Orthoglide().workspace_grid(3).shape
        (27, 3)
        """
        return _workspace.workspace_grid(self, n)

    @overload
    def contains(self, p: Pose) -> bool: ...
    @overload
    def contains(self, p: PoseBatch) -> BoolArray1: ...
    @overload
    def contains(self, p: Poses) -> bool | BoolArray1: ...

    def contains(self, p: Poses) -> bool | BoolArray1:
        """Whether poses lie in the declared workspace (boundary included).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        bool or ndarray
            A bool for one pose, a bool array (N,) for a batch.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.contains(m.O), m.contains([[0, 0, 0], [500, 0, 0]]).tolist()
        (True, [True, False])
        """
        return _workspace.contains(self, p)

    def worst_pose(
        self,
        tol: Tolerances,
        measure: str = "position",
        kind: str = "worst_case",
        threshold: float | None = None,
        n: int = 11,
    ) -> WorstPose:
        """The pose of the workspace where the error is worst, for tolerances tol: a grid of n points
        per axis (``workspace_grid(n)``) and a bounded local search (L-BFGS-B) from its worst poses.
        Needs scipy (``pip install "pkmsens[synthesis]"``).

        Parameters
        ----------
        tol : Tolerances
            The tolerances.
        measure : {"position", "orientation"}, optional
            |dp| (mm) or |dtheta| (rad).
        kind : {"worst_case", "probability"}, optional
            The largest exact worst case over the tolerance box, or the smallest closed-form
            P(|error| <= threshold) (normal errors).
        threshold : float or None, optional
            The threshold of kind="probability", mm or rad.
        n : int, optional
            Grid points per axis.

        Returns
        -------
        WorstPose
            pose (mm), value, and the grid's worst pose and value.

        Raises
        ------
        ValueError
            An unknown measure or kind, or kind="probability" without a threshold.
        ImportError
            scipy is not installed.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> w = m.worst_pose(pkmsens.Tolerances(), n=3)
        >>> w.value >= m.worst_case(m.O, pkmsens.Tolerances()).position
        True
        """
        return _worst_pose.worst_pose(self, tol, measure, kind, threshold, n)

    # ---- synthesis (_synthesis.py) -------------------------------------------

    def allocate_tolerances(
        self,
        position: float | None = None,
        orientation: float | None = None,
        probability: float | None = 0.99,
        poses: npt.ArrayLike | None = None,
        groups: str | Mapping[str, Sequence[str]] = "type",
        cost: str | Callable[[np.ndarray], float] | Mapping[str, Any] = "reciprocal",
        bounds: Mapping[str, tuple[float, float]] | None = None,
        distribution: str = "normal",
        k_sigma: float = 3.0,
        parameters: str = "raw",
        *,
        grid: int = 11,
        check_samples: int = 20000,
        seed: SeedLike = 0,
        start: Mapping[str, float] | npt.ArrayLike | None = None,
        joint: bool = False,
        shift: float = 0.0,
        verify_samples: int | None = None,
        correlation: Mapping[str, tuple[Sequence[str], float]] | None = None,
        calibrated: Any = None,
        wrench: npt.ArrayLike | None = None,
    ) -> Allocation:
        """The cheapest tolerances that meet an accuracy requirement at every pose of a set
        (docs/synthesis.md).

        A cutting-plane method: the requirement is enforced at the poses where it binds, found by a
        grid of the workspace and a local search between its points; the result is checked by Monte
        Carlo on the exact model (``Allocation.check``). Needs scipy (``pip install "pkmsens[synthesis]"``).

        Parameters
        ----------
        position : float or None, optional
            The allowed |dp|, mm (give position and/or orientation).
        orientation : float or None, optional
            The allowed |dtheta|, rad.
        probability : float or None, optional
            The required P(|dp| <= position) (and P(|dtheta| <= orientation)) in (0, 1), for normal
            errors with sigma = t / k_sigma on the linear model (closed form); None: a worst-case
            requirement (the exact max over the tolerance box).
        poses : array_like or None, optional
            (N, 3) mm; None: the whole declared workspace (a grid of ``grid`` points per axis plus a
            local search for the worst pose).
        groups : str or mapping, optional
            "type" (one tolerance per parameter type for all legs: 20 variables), "parameter" (one per
            parameter) or {name: [labels or types]} covering every parameter.
        cost : str, callable or mapping, optional
            "reciprocal" (sum of t_ref / t, t_ref = 0.05 mm for lengths and 0.03 deg for angles: 60 at
            the reference); a callable f(t) -> float of the tolerances (K,) (mm, rad); or a dict
            {"model": "reciprocal" | "power" | "exponential", "a", "b", "k", "c", "reference"} for
            a + b / t^k or a + b exp(-c t), each a number or {"length" | "angle" | group | label |
            type: number}, and "reference": {"length": mm, "angle": rad}; the defaults are unit-free
            (power b = t_ref^k, exponential b = e and c = 1 / t_ref: docs/math.md#cost-model).
        bounds : mapping or None, optional
            None (t_ref / 100 to 100 t_ref) or {"length" | "angle" | group: (lower, upper)}.
        distribution : {"normal", "uniform", "truncnormal"}, optional
            The distribution of the allocated Tolerances. "uniform" or "truncnormal" (or shift > 0)
            with a probability: the normal allocation of the same second moments, scaled so that the
            exact-model Monte Carlo probability at the binding poses equals the requirement, verified
            with verify_samples fresh samples per binding pose (docs/math.md#distributions); every
            result states the distribution (requirement["distribution"], ["k_sigma"], ["shift"]).
        k_sigma : float, optional
            sigma = t / k_sigma.
        parameters : {"raw", "paper"}, optional
            The 60 raw errors or the 33 parameters of J.
        grid : int, optional
            Grid points per axis of the workspace (poses=None), 2 to 61.
        check_samples : int, optional
            Monte Carlo samples per active pose for ``Allocation.check``.
        seed : int, numpy.random.Generator, numpy.random.SeedSequence or None, optional
            The seed of the check (as ``Machine.monte_carlo``).
        start : mapping, array_like or None, optional
            The first iterate: {group: tolerance} or one value per group; default the uniform baseline.
        joint : bool, optional
            With position, orientation and probability: the joint requirement P(|dp| <= position and
            |dtheta| <= orientation) >= probability at every pose, instead of each met separately
            (docs/math.md#joint-probability).
        shift : float, optional
            A process shift: each error's mean offset by shift * t_k, with the worst signs.
        verify_samples : int or None, optional
            Fresh exact-model samples per binding pose for non-normal errors (default 10^6).
        correlation : mapping or None, optional
            {name: (members, rho)}: the members (labels or types, one tolerance group) are drawn with a
            shared correlation rho in [0, 1] (1: one draw, e.g. bars machined together).
        calibrated : str, CalibrationDesign, Measurements or None, optional
            "position" | "pose" | "height" (a calibration of that kind is planned) or a design: the
            requirement is met after compensation, on the errors the calibration cannot see
            (docs/math.md#calibrated-errors); tolerances that then act on nothing go to their upper bound.
        wrench : array_like (6,) or None, optional
            A working load (force N, moment N mm) at the tool point, base frame. Its elastic deflection
            (linear, ``Machine.deflection`` with the machine's elastic data) is deterministic, so the
            geometric errors may only use what it leaves: at each pose p the thresholds become
            position - |dp_el(p)| and orientation - |dtheta_el(p)| (conservative by the triangle
            inequality, docs/synthesis.md#deflection). ``requirement["wrench"]`` and
            ``requirement["elastic"]`` (the largest deflection evaluated, where, and its share of each
            threshold) record it; ``check`` samples against the reduced thresholds. None: no load.

        Returns
        -------
        Allocation
            tolerances, cost, baseline, active_poses, probability or worst_case, iterations, check, ...

        Raises
        ------
        ValueError
            A requirement that is missing, malformed or infeasible (the message says which); a wrench
            whose deflection alone reaches the requirement at a pose (nothing is left to the
            tolerances), of another shape than (6,), or a machine without elastic data.
        ImportError
            scipy is not installed.

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> # worst case |dp| <= 0.3 mm at Q2 (probability=0.99 is the default requirement)
        >>> a = m.allocate_tolerances(position=0.3, probability=None, poses=np.array([m.Q2]), check_samples=500)
        >>> a.cost < a.baseline.cost, bool(a.worst_case.position.max() <= 0.3 + 1e-9)
        (True, True)
        """
        return _synthesis.allocate_tolerances(
            self,
            position,
            orientation,
            probability,
            poses,
            groups,
            cost,
            bounds,
            distribution,
            k_sigma,
            parameters,
            grid=grid,
            check_samples=check_samples,
            seed=seed,
            start=start,
            joint=joint,
            shift=shift,
            verify_samples=verify_samples,
            correlation=correlation,
            calibrated=calibrated,
            wrench=wrench,
        )

    def joint_probability(self, p: Poses, tol: Tolerances, position: float, orientation: float) -> Any:
        """Closed-form P(|dp| <= position and |dtheta| <= orientation) (mm, rad) for normal errors
        on the linear model, at pose p (3,) (a float) or a batch (N, 3) ((N,)): the 6-D Gaussian of
        (dp, dtheta), by the ray decomposition of docs/math.md#joint-probability (absolute error
        below 1e-6 against a high-order reference on the Orthoglide; the marginals are exact).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        tol : Tolerances
            Normal tolerances (sigma = t / k_sigma).
        position : float
            The allowed |dp|, mm (> 0).
        orientation : float
            The allowed |dtheta|, rad (> 0).

        Returns
        -------
        float or ndarray
            The joint probability (a float for one pose, (N,) for a batch).

        Raises
        ------
        ValueError
            Another distribution, a threshold that is not > 0, an unreachable pose.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> round(m.joint_probability(m.Q2, pkmsens.Tolerances(), 0.3, 0.004363), 4)
        0.9877
        """
        return _tolerance_analysis.joint_probability(self, p, tol, position, orientation)

    def check_specification(
        self,
        spec: Any,
        requirement: dict,
        poses: npt.ArrayLike | None = None,
        grid: int = 11,
        samples: int | None = None,
        seed: int = 0,
    ) -> Any:
        """Re-check a full per-parameter specification (Tolerances, a Specification, or {raw label:
        tolerance} in mm and rad) against requirement {"position": mm, "orientation": rad,
        "probability": P or None, "joint": bool}: closed form at every pose of the grid (or poses),
        exact-model Monte Carlo at the three binding poses with samples per pose (default
        n = ceil(9 P (1 - P) / 0.001^2), 89100 for P = 0.99: a miss of 0.001 is 3 standard errors).

        Parameters
        ----------
        spec : Tolerances, Specification or mapping
            The specification: every raw error's tolerance (mm, rad).
        requirement : dict
            {"position": mm, "orientation": rad, "probability": P or None, "joint": bool}.
        poses : array_like or None, optional
            (N, 3) mm; None: a grid of the workspace.
        grid : int, optional
            Points per axis of that grid.
        samples : int or None, optional
            Exact-model Monte Carlo samples per binding pose (None: the count above).
        seed : int, optional
            The Monte Carlo seed.

        Returns
        -------
        SpecificationCheck
            holds, the probabilities and worst cases at every pose, the binding poses, n, ...

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> req = {"position": 0.3, "orientation": 0.004363, "probability": 0.9}
        >>> c = m.check_specification(pkmsens.Tolerances(), req, grid=3, samples=2000)
        >>> c.holds, len(c.binding_poses)
        (True, 3)
        """
        return specification.check_specification(self, spec, requirement, poses, grid, samples, seed)

    def contributions(self, p: Poses, tol: Tolerances) -> Contributions:
        """Per parameter: its share of the variance of dp and of dtheta, t_k^2 |J_:k|^2 / sum, and its
        worst-case contribution t_k |J_:k| (mm, rad).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        tol : Tolerances
            The tolerances t_k.

        Returns
        -------
        Contributions
            Shares and contributions by parameter label (a batch adds a leading N axis).

        Raises
        ------
        pkmsens.UnreachablePoseError
            A pose out of reach.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> c = m.contributions(m.Q2, pkmsens.Tolerances())
        >>> c.ranking(top=1)[0][0]
        'dthAy1'
        """
        return _synthesis.contributions(self, p, tol)

    @overload
    def quantile(self, p: Pose, tol: Tolerances, q: float) -> tuple[float, float]: ...
    @overload
    def quantile(self, p: PoseBatch, tol: Tolerances, q: float) -> tuple[Array1, Array1]: ...
    @overload
    def quantile(self, p: Poses, tol: Tolerances, q: npt.ArrayLike) -> tuple[Any, Any]: ...

    def quantile(self, p: Poses, tol: Tolerances, q: npt.ArrayLike) -> tuple[Any, Any]:
        """Closed-form q-quantiles of |dp| (mm) and |dtheta| (rad) for normal errors on the linear
        model (the inverse of the generalized chi-square CDF of ``probability``).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        tol : Tolerances
            Tolerances with ``distribution="normal"``.
        q : float or array_like
            Probabilities in (0, 1).

        Returns
        -------
        tuple
            (position, orientation): two floats, or arrays of shape q.shape (one pose) or
            (N,) + q.shape (a batch).

        Raises
        ------
        ValueError
            Another distribution, or q outside (0, 1).

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> qp, qo = m.quantile(m.Q2, pkmsens.Tolerances(), 0.5)
        >>> round(qp, 4)
        0.1211
        """
        return _error_map.quantile(self, p, tol, q)

    # ---- calibration (_calibration.py) ---------------------------------------

    def with_errors(self, errors: npt.ArrayLike) -> RealMachine:
        """The real machine with these raw errors: where it goes at commanded joint coordinates
        (``forward_kinematics``, ``pose``), the commands that compensate its position error
        (``inverse_kinematics``), simulated measurements (``measure``).

        Parameters
        ----------
        errors : array_like
            The 60 raw errors in ``RAW_PARAMETERS`` order, mm and rad.

        Returns
        -------
        RealMachine

        Raises
        ------
        ValueError
            Not 60 finite numbers.

        Warns
        -----
        UnitsWarning
            An angle error above 0.1 rad (degrees given as radians?), at the caller's line.

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> real = m.with_errors(np.full(60, 1e-3))
        >>> float(np.abs(real.forward_kinematics(m.inverse_kinematics(m.O)) - m.O).max()) > 0
        True
        """
        return _calibration.with_errors(self, errors)

    def identifiability(
        self,
        measurements: Measurements | CalibrationDesign,
        parameters: Sequence[str] | None = None,
        nuisance: str | Sequence[str] | None = None,
        errors: npt.ArrayLike | None = None,
        rtol: float = 1e-8,
    ) -> Identifiability:
        """What a set of measurements can tell apart (docs/math.md#identifiability): rank, singular
        values, condition number, observability indices O1-O5, base parameters, the unidentifiable
        combinations (also in plain words) and the covariance of the base parameters.

        Parameters
        ----------
        measurements : Measurements or CalibrationDesign
            The measurements (their values are not used, their points and sigmas are).
        parameters : sequence of str or None, optional
            Raw labels to consider (default all 60).
        nuisance : {None, "frame", "bed"} or sequence of them, optional
            Nuisance parameters estimated jointly and reported apart: the instrument frame (position
            and pose measurements) and/or the bed plane (heights).
        errors : array_like or None, optional
            The raw errors (60,) at which the Jacobian is taken (default 0).
        rtol : float, optional
            Relative singular-value threshold of the rank.

        Returns
        -------
        Identifiability

        Raises
        ------
        TypeError
            measurements of another type.
        ValueError
            Unknown labels or nuisance names.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> d = m.design_calibration(m.calibration_grid(4), k=12)
        >>> m.identifiability(d).rank
        27
        """
        return _calibration.identifiability(self, measurements, parameters, nuisance, errors, rtol)

    def calibration_grid(self, n: int = 11, z: npt.ArrayLike | None = None) -> np.ndarray:
        """Candidate poses for a calibration on the workspace: n per axis for a box; for a cylinder, a
        square grid of n x n clipped to the disc, at n heights (or at the heights z).

        Parameters
        ----------
        n : int, optional
            Points per axis (>= 2).
        z : array_like or None, optional
            The heights of a cylinder's layers, mm (default n heights over its z range).

        Returns
        -------
        ndarray
            (M, 3) poses, mm.

        Examples
        --------
        >>> import pkmsens
        >>> pkmsens.LinearDelta().calibration_grid(3).shape
        (15, 3)
        """
        return _calibration.calibration_grid(self, n, z)

    def design_calibration(
        self,
        candidates: npt.ArrayLike | None = None,
        kind: str = "position",
        k: int = 30,
        criterion: str = "D",
        parameters: Sequence[str] | None = None,
        nuisance: str | Sequence[str] | None = None,
        joints: bool = False,
        sigma: float = 1.0,
        sigma_angle: float | None = None,
        max_passes: int = 10,
    ) -> CalibrationDesign:
        """Pick k measurement points from candidates maximising the D criterion (log det of the
        information matrix on the base parameters) or the E criterion (its smallest eigenvalue):
        greedy forward selection, then exchange passes (Fedorov) until no swap improves
        (docs/math.md#measurement-design).

        Parameters
        ----------
        candidates : array_like or None, optional
            Poses (N, 3) mm, or commanded joint coordinates when joints=True; default
            ``calibration_grid()``.
        kind : {"position", "pose", "height"}, optional
            What is measured at each point.
        k : int, optional
            The number of points.
        criterion : {"D", "E"}, optional
            The design criterion.
        parameters : sequence of str or None, optional
            Raw labels to identify (default all 60).
        nuisance : {None, "frame", "bed"} or sequence of them, optional
            Nuisance parameters estimated jointly and reported apart: the instrument frame (position
            and pose measurements) and/or the bed plane (heights).
        joints : bool, optional
            candidates are joint coordinates rho (mm).
        sigma : float, optional
            The measurements' standard deviation (mm) used in the information matrix.
        sigma_angle : float or None, optional
            Of the angles (rad); default sigma / L.
        max_passes : int, optional
            Exchange passes at most.

        Returns
        -------
        CalibrationDesign
            indices, points (mm), rho (mm), observability, value, base_parameters, measurements
            (unit-sigma placeholders for ``identifiability``), passes, swaps.

        Raises
        ------
        ValueError
            An unknown kind or criterion, k larger than the candidates, or fewer rows than the base
            parameters.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> d = m.design_calibration(m.calibration_grid(4), k=12)
        >>> d.rho.shape, d.criterion
        ((12, 3), 'D')
        """
        return _calibration.design_calibration(
            self, candidates, kind, k, criterion, parameters, nuisance, joints, sigma, sigma_angle, max_passes
        )

    def design_measurements(
        self,
        candidates: Measurements,
        k: int,
        criterion: str = "D",
        given: Measurements | None = None,
        parameters: Sequence[str] | None = None,
        nuisance: str | Sequence[str] | None = None,
        max_passes: int = 10,
    ) -> CalibrationDesign:
        """Pick k of the candidate measurements (any kinds: probe heights on the bed, distances between
        points of a printable object...; their values are not used) maximising the D or E criterion on
        top of the measurements already taken: greedy forward selection, then exchange passes.

        Parameters
        ----------
        candidates : Measurements
            The candidates, of one kind.
        k : int
            How many to pick.
        criterion : {"D", "E"}, optional
            The design criterion.
        given : Measurements or None, optional
            Measurements already taken.
        parameters : sequence of str or None, optional
            Raw labels to identify (default all 60).
        nuisance : {None, "frame", "bed"} or sequence of them, optional
            Nuisance parameters estimated jointly and reported apart: the instrument frame (position
            and pose measurements) and/or the bed plane (heights).
        max_passes : int, optional
            Exchange passes at most.

        Returns
        -------
        CalibrationDesign
            ``points``: where the chosen measurements' (first) commanded points put the nominal
            platform (mm).

        Raises
        ------
        ValueError
            Candidates of several kinds, k too large, or fewer rows than the base parameters (the
            message gives the k needed).

        Examples
        --------
        >>> import pkmsens
        >>> ld = pkmsens.LinearDelta()
        >>> real = ld.with_errors([0.0] * 60)
        >>> cand = real.measure("height", ld.inverse_kinematics(ld.calibration_grid(7, z=[0.0])))
        >>> len(ld.design_measurements(cand, 25).measurements)
        25
        """
        return _calibration.design_measurements(self, candidates, k, criterion, given, parameters, nuisance, max_passes)

    def identify(
        self,
        measurements: Measurements | CalibrationDesign,
        prior: Tolerances | str | None = None,
        parameters: Sequence[str] | None = None,
        nuisance: str | Sequence[str] | None = None,
        max_iterations: int = 50,
        rtol: float = 1e-8,
        check: bool = True,
        base_errors: npt.ArrayLike | None = None,
    ) -> CalibrationFit:
        """Estimate the raw errors of the real machine from its measurements (docs/math.md#identification).

        Without a prior: Gauss-Newton / Levenberg-Marquardt on the base parameters (the others fixed
        at 0). With a prior (a Tolerances on the raw errors, read as e ~ N(0, S)): the MAP problem
        min |r / sigma|^2 + e^T S^-1 e over all (or the given) parameters, and ``fit.evidence`` the
        Laplace approximation of the log marginal likelihood. The exact model and its exact Jacobian
        are used throughout, so the iterations converge quadratically.

        Parameters
        ----------
        measurements : Measurements or CalibrationDesign
            The measurements (a design's placeholders are noise-free).
        prior : Tolerances, "auto" or None, optional
            None: no prior; "auto": the machine's default prior (``pkmsens.priors.default_prior``)
            scaled by the factor of AUTO_SCALES with the largest evidence (``fit.prior_scale``,
            ``fit.evidence_scan``).
        parameters : sequence of str or None, optional
            Raw labels to estimate (default all).
        nuisance : {None, "frame", "bed"} or sequence of them, optional
            Nuisance parameters estimated jointly and reported apart: the instrument frame (position
            and pose measurements) and/or the bed plane (heights).
        max_iterations : int, optional
            Iterations at most.
        rtol : float, optional
            Relative convergence tolerance (and the rank threshold).
        check : bool, optional
            Warn (CalibrationWarning, naming the likely cause) when the fit did not converge, its
            chi-square per degree of freedom is far above 1 or estimates are many prior sigmas out.
        base_errors : array_like or None, optional
            Raw errors (60,) the estimate starts from and the prior is centred on (e.g. a delta
            printer's current firmware configuration, ``FirmwareModel.errors``); ``fit.errors`` are
            then base_errors + the estimated change.

        Returns
        -------
        CalibrationFit
            errors (60,) mm and rad, their std, the calibrated ``machine``, residuals, chi2...

        Raises
        ------
        TypeError
            measurements or prior of another type.
        ValueError
            Unknown labels, an unknown prior name, or no measurement.

        Warns
        -----
        CalibrationWarning
            With check=True, a fit that did not converge or does not explain the data.

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> real = m.with_errors(np.linspace(-1e-3, 1e-3, 60))
        >>> meas = real.measure("position", m.design_calibration(m.calibration_grid(4), k=12).rho, noise=0.005, seed=1)
        >>> fit = m.identify(meas)
        >>> fit.converged, len(fit.estimated)
        (True, 27)
        """
        return _calibration.identify(
            self, measurements, prior, parameters, nuisance, max_iterations, rtol, check, base_errors
        )

    # ---- stiffness (_stiffness.py) -------------------------------------------

    @property
    def elastic(self) -> dict | None:
        """The machine's default elastic data (a copy, the layout of the machine file's [elastic]
        table; units N, mm, rad), or None when its machine file has none."""
        return _stiffness.elastic(self)

    @property
    def elastic_source(self) -> str | None:
        """Where the default elastic data come from (the [elastic] table's source), or None."""
        return _stiffness.elastic_source(self)

    def stiffness(self, p: Poses, elastic: dict | None = None) -> Array:
        """The 6x6 Cartesian stiffness at the tool point by the virtual-joint method
        (docs/math.md#stiffness).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        elastic : dict, optional
            Tables replacing those of the machine's elastic data (the layout of ``m.elastic``).

        Returns
        -------
        ndarray
            (6, 6) or (N, 6, 6): rows and columns (dp mm, dtheta rad) against (force N, moment N mm).

        Raises
        ------
        ValueError
            The machine has no elastic data, a bad value in them, an unreachable pose.
        pkmsens.SingularPoseError
            A pose where the legs leave a motion of the platform unresisted.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> round(float(m.stiffness(m.O)[0, 0]))
        7527
        """
        return _stiffness.stiffness(self, p, elastic)

    def leg_stiffness(self, p: Poses, elastic: dict | None = None) -> Array:
        """Each leg's 6x6 stiffness at the tool point; the three sum to ``stiffness(p)``.

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        elastic : dict, optional
            As ``stiffness``.

        Returns
        -------
        ndarray
            (3, 6, 6) or (N, 3, 6, 6), units as ``stiffness``.

        Raises
        ------
        ValueError
            As ``stiffness``.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.leg_stiffness(m.O).shape
        (3, 6, 6)
        """
        return _stiffness.leg_stiffness(self, p, elastic)

    def stiffness_indices(self, p: Poses, elastic: dict | None = None) -> StiffnessIndices:
        """Translational (N/mm) and rotational (N mm/rad) stiffness eigenvalues and directions.

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        elastic : dict, optional
            As ``stiffness``.

        Returns
        -------
        StiffnessIndices

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> [round(float(k)) for k in m.stiffness_indices(m.Q2).translational]
        [1193, 1193, 23005]
        """
        return _stiffness.stiffness_indices(self, p, elastic)

    def deflection(
        self,
        p: Poses,
        wrench: npt.ArrayLike,
        nonlinear: bool = False,
        elastic: dict | None = None,
    ) -> Deflection:
        """The tool point's displacement under a wrench (docs/math.md#stiffness).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        wrench : array_like
            (force N, moment N mm) at the tool point, base frame: (6,), or (N, 6) for a batch.
        nonlinear : bool, optional
            Follow the load path with the geometry and the bars' axial forces updated
            (docs/math.md#stiffness-nonlinear); False: dx = K^-1 w.
        elastic : dict, optional
            As ``stiffness``.

        Returns
        -------
        Deflection

        Raises
        ------
        ValueError
            As ``stiffness``; a wrench of another shape.
        pkmsens.NotConvergedError
            The non-linear path does not settle (a load near buckling or the workspace edge).

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> round(float(m.deflection(m.O, [0, 0, -100, 0, 0, 0]).dp[2]) * 1000, 2)
        -13.29
        """
        return _stiffness.deflection(self, p, wrench, nonlinear, elastic)

    def error_budget(
        self,
        p: Poses,
        tolerances: Tolerances,
        wrench: npt.ArrayLike = MACHINING_WRENCH,
        quantile: float | None = None,
        nonlinear: bool = False,
        elastic: dict | None = None,
    ) -> ErrorBudget:
        """Geometric plus elastic position error, with the share of each (docs/math.md#error-budget).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        tolerances : Tolerances
            The geometric tolerances.
        wrench : array_like, optional
            The working load (force N, moment N mm) at the tool point; default 100 N along x.
        quantile : float, optional
            None: the geometric part is the exact worst case over the tolerance box; a
            probability q in (0, 1): its closed-form q-quantile (normal errors).
        nonlinear, elastic : optional
            As ``deflection``.

        Returns
        -------
        ErrorBudget

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> b = m.error_budget(m.O, pkmsens.Tolerances(), [0, 0, -100, 0, 0, 0])
        >>> round(b.elastic * 1000, 2), round(b.elastic_share, 4)
        (13.29, 0.0369)
        """
        return _stiffness.error_budget(self, p, tolerances, wrench, quantile, nonlinear, elastic)

    def stiffness_sensitivity_correlation(
        self, poses: Poses | None = None, n: int = 7, elastic: dict | None = None
    ) -> dict:
        """How the smallest translational stiffness relates to the sensitivity indices mu over
        the workspace (docs/math.md#stiffness-sensitivity).

        Parameters
        ----------
        poses : array_like, optional
            (N, 3) poses, mm; default ``workspace_grid(n)``.
        n : int, optional
            Grid points per axis when poses is None.
        elastic : dict, optional
            As ``stiffness``.

        Returns
        -------
        dict
            ``k_min`` (N,) the smallest translational stiffness (N/mm), ``mu`` (N, 11),
            ``pearson`` and ``spearman`` (11,): the correlations of k_min with each mu_k (NaN
            where mu_k is constant), ``pearson_norm`` and ``spearman_norm``: with |mu|, and
            ``argmin`` / ``argmax_mu``: the least stiff pose and the pose of largest |mu|;
            ``kr_min`` (N,) the smallest rotational stiffness (N mm/rad) and
            ``pearson_rotational_nu``, ``spearman_rotational_nu``: its correlations with |nu|.

        Examples
        --------
        >>> import pkmsens
        >>> c = pkmsens.Orthoglide().stiffness_sensitivity_correlation(n=5)
        >>> bool(c["spearman_norm"] < -0.5)
        True
        """
        return _stiffness.stiffness_sensitivity_correlation(self, poses, n, elastic)

    def stiffness_map(
        self,
        tolerances: Tolerances | None = None,
        wrench: npt.ArrayLike = MACHINING_WRENCH,
        poses: Poses | None = None,
        n: int = 7,
        elastic: dict | None = None,
    ) -> dict:
        """Maps over the workspace (docs/math.md#stiffness-sensitivity): the smallest translational
        and rotational stiffness and their directions, the deflection under a machining load
        beside the geometric worst case of the tolerances, and the sensitivity indices.

        Parameters
        ----------
        tolerances : Tolerances, optional
            The geometric tolerances (default: the paper's, ``Tolerances()``).
        wrench : array_like, optional
            The machining load (force N, moment N mm) at the tool point; default 100 N along x.
        poses : array_like, optional
            (N, 3) poses, mm; default ``workspace_grid(n)``.
        n : int, optional
            Grid points per axis when poses is None.
        elastic : dict, optional
            As ``stiffness``.

        Returns
        -------
        dict
            ``poses`` (N, 3); ``k_min`` (N,) N/mm and ``k_min_direction`` (N, 3); ``kr_min`` (N,)
            N mm/rad and ``kr_min_direction`` (N, 3); ``deflection`` (N,) |dp| under the wrench
            (mm); ``geometric`` (N,) the worst-case |dp| of the tolerances (mm); ``elastic_share``
            (N,); ``mu`` (N, 11), ``nu`` (N, 6).

        Examples
        --------
        >>> import pkmsens
        >>> mp = pkmsens.Orthoglide().stiffness_map(n=3)
        >>> mp["k_min"].shape, bool(mp["k_min"].min() > 1000)
        ((27,), True)
        """
        return _stiffness.stiffness_map(self, tolerances, wrench, poses, n, elastic)

    def stiffness_dimension_sensitivity(
        self, p: Poses, elastic: dict | None = None, relative_step: float = 1e-5
    ) -> dict:
        """How the smallest translational stiffness k_min changes with each dimension
        (docs/math.md#stiffness-sensitivity): dk_min / d(dimension), by central differences on
        machines built with that dimension moved by +-h (h = relative_step times its value, the
        other dimensions held, derived ones included).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.
        elastic : dict, optional
            As ``stiffness``.
        relative_step : float, optional
            The relative step h / value, in (0, 0.01].

        Returns
        -------
        dict
            {dimension name: dk_min/d(dimension)} in N/mm per mm, floats for one pose, (N,) arrays
            for a batch.

        Raises
        ------
        ValueError
            relative_step out of range; as ``stiffness`` (a step that makes a pose unreachable).

        Examples
        --------
        >>> import pkmsens
        >>> s = pkmsens.Orthoglide().stiffness_dimension_sensitivity([0.0, 0.0, 0.0])
        >>> sorted(s)
        ['L', 'a', 'd', 'r']
        """
        return _stiffness.stiffness_dimension_sensitivity(self, p, elastic, relative_step)


class Orthoglide(Machine):
    """The Orthoglide (docs/math.md#machine-model): three orthogonal linear guides and parallelogram
    legs. Its ``default_thresholds`` are the paper's accuracy requirement, 0.3 mm and 0.25 deg.

    Parameters
    ----------
    L : float, optional
        Length of the parallelogram bars, mm.
    d : float, optional
        Width of the parallelograms, mm.
    r : float, optional
        Distance from the platform point P to the joints C_i, mm.
    a : float or None, optional
        Distance from O to the guide origins A_i, mm; None: the start of the stroke that covers the
        workspace cube, a = r + L + 73.21.

    Raises
    ------
    ValueError
        A dimension the core refuses.

    Examples
    --------
    >>> import pkmsens
    >>> pkmsens.Orthoglide()
    Orthoglide(L=310.58, d=80, r=31, a=414.79)
    """

    # Dimensions (mm) and named points (mm), set as read-only attributes by Machine.__init_subclass__.
    L: float
    d: float
    r: float
    a: float
    Q1: Point
    O: Point
    Q2: Point

    _machine_name = "orthoglide"
    #: The paper's accuracy requirement: 0.3 mm and 0.25 deg (in rad).
    default_thresholds = (0.3, float(np.deg2rad(0.25)))

    def __init__(self, L: float = 310.58, d: float = 80.0, r: float = 31.0, a: float | None = None):
        super().__init__(L=L, d=d, r=r, a=a)


class LinearDelta(Machine):
    """The linear Delta / Kossel-type machine (docs/math.md#linear-delta): towers at 210, 330 and 90
    degrees with vertical guides. No default thresholds (``default_thresholds`` is (None, None)).

    Parameters
    ----------
    L : float, optional
        Rod (diagonal) length, mm.
    R_a : float, optional
        Carriage-joint radius, mm (firmware delta_radius = R_a - r_e).
    r_e : float, optional
        Effector-joint radius, mm.
    d : float, optional
        Rod spacing, mm (an assumption, not a firmware value).

    Raises
    ------
    ValueError
        A dimension the core refuses.

    Examples
    --------
    >>> import pkmsens
    >>> pkmsens.LinearDelta(L=250.0).L
    250.0
    """

    # Dimensions (mm) and named points (mm), set as read-only attributes by Machine.__init_subclass__.
    L: float
    R_a: float
    r_e: float
    d: float
    O: Point
    center: Point
    top: Point
    toward_tower1: Point
    away_from_tower1: Point

    _machine_name = "linear_delta"

    def __init__(self, L: float = 269.0, R_a: float = 164.4, r_e: float = 30.0, d: float = 50.0):
        super().__init__(L=L, R_a=R_a, r_e=r_e, d=d)


class UraneSX(Machine):
    """The UraneSX-type linear Delta machining centre (docs/catalogue.md): the linear Delta's
    kinematics (vertical guides at 210, 330 and 90 degrees) at machine-tool proportions, with a
    300 x 300 x 200 mm working box. The dimensions are assumed, not the maker's data.

    Parameters
    ----------
    L : float, optional
        Length of the parallelogram bars, mm.
    R_a : float, optional
        Radius of the guide lines, mm.
    r_e : float, optional
        Radius of the spindle-head joints, mm.
    d : float, optional
        Width of the parallelograms, mm.

    Raises
    ------
    ValueError
        A dimension the core refuses.

    Examples
    --------
    >>> import pkmsens
    >>> pkmsens.UraneSX().workspace_info["type"]
    'box'
    """

    # Dimensions (mm) and named points (mm), set as read-only attributes by Machine.__init_subclass__.
    L: float
    R_a: float
    r_e: float
    d: float
    O: Point
    low_corner: Point
    high_corner: Point

    _machine_name = "urane_sx"

    def __init__(self, L: float = 700.0, R_a: float = 500.0, r_e: float = 120.0, d: float = 150.0):
        super().__init__(L=L, R_a=R_a, r_e=r_e, d=d)


class Triaglide(Machine):
    """The Triaglide-type machine (docs/catalogue.md): three parallel, coplanar horizontal guides
    along x, the outer carriages behind the platform and the middle one ahead of it. The
    dimensions are assumed.

    Parameters
    ----------
    L : float, optional
        Length of the parallelogram bars, mm.
    d : float, optional
        Width of the parallelograms, mm.
    s : float, optional
        Spacing of the guides (the outer ones at y = -s and y = s), mm.
    h_g : float, optional
        Height of the plane of the guides above O, mm.
    r : float, optional
        Distance along x from the platform point P to the joints C_i, mm.
    a : float, optional
        Distance along x from O back to the guide origins, mm (rho_i = 0 there).

    Raises
    ------
    ValueError
        A dimension the core refuses.

    Examples
    --------
    >>> import pkmsens
    >>> pkmsens.Triaglide(s=140.0).s
    140.0
    """

    # Dimensions (mm) and named points (mm), set as read-only attributes by Machine.__init_subclass__.
    L: float
    d: float
    s: float
    h_g: float
    r: float
    a: float
    O: Point
    low_corner: Point
    high_corner: Point

    _machine_name = "triaglide"

    def __init__(
        self, L: float = 350.0, d: float = 60.0, s: float = 150.0, h_g: float = 200.0, r: float = 40.0, a: float = 600.0
    ):
        super().__init__(L=L, d=d, s=s, h_g=h_g, r=r, a=a)


class InclinedDelta(Machine):
    """A linear Delta whose guides are inclined 30 degrees from the vertical, leaning outwards
    (docs/catalogue.md): isotropic at its point ``iso``, which, like its cylindrical workspace,
    follows the dimensions. The dimensions are assumed.

    Parameters
    ----------
    L : float, optional
        Length of the parallelogram bars, mm.
    R_a : float, optional
        Radius of the guide origins (at z = 0), mm.
    r_e : float, optional
        Radius of the effector joints, mm.
    d : float, optional
        Width of the parallelograms, mm.

    Raises
    ------
    ValueError
        A dimension the core refuses.

    Examples
    --------
    >>> import pkmsens
    >>> m = pkmsens.InclinedDelta()
    >>> [round(float(v), 3) for v in m.velocity_transmission_factors(m.iso)]
    [0.908, 0.908, 0.908]
    """

    # Dimensions (mm) and named points (mm), set as read-only attributes by Machine.__init_subclass__.
    L: float
    R_a: float
    r_e: float
    d: float
    iso: Point
    O: Point

    _machine_name = "inclined_delta"

    def __init__(self, L: float = 300.0, R_a: float = 190.0, r_e: float = 40.0, d: float = 60.0):
        super().__init__(L=L, R_a=R_a, r_e=r_e, d=d)


def machine(name: str, **dims: float | None) -> Machine:
    """Any generated machine by name, with dimensions by keyword.

    The registered classes (Orthoglide, LinearDelta, UraneSX, Triaglide, InclinedDelta) are
    returned for their machines; a machine
    added by a user (a new file in machines/, regenerated and rebuilt) gets a Machine subclass
    named after its class_name.

    Parameters
    ----------
    name : str
        A machine name of ``pkmsens.machines()``.
    **dims : float or None
        Dimensions (mm) by name.

    Returns
    -------
    Machine

    Raises
    ------
    ValueError
        An unknown machine name (the available ones are listed) or dimension value.
    TypeError
        An unknown dimension name.

    Examples
    --------
    >>> import pkmsens
    >>> pkmsens.machine("linear_delta", L=250.0)
    LinearDelta(L=250, R_a=164.4, r_e=30, d=50)
    """
    infos = {m["name"]: m for m in _core.machines()}
    if not isinstance(name, str) or name not in infos:
        raise ValueError(
            f"unknown machine {name!r}; available: {', '.join(infos)} (a machine file: pkmsens.load_machine(path))"
        )
    for cls in Machine.__subclasses__():
        if cls._machine_name == name and cls.__name__ == infos[name]["class_name"]:
            return cls(**dims)
    cls = type(infos[name]["class_name"], (Machine,), {"_machine_name": name, "__doc__": infos[name]["description"]})
    return cls(**dims)


def _rebuild_machine(name: str, dims: dict, errors=None) -> Machine:
    """Unpickles a machine: pkmsens.machine(name, **dims), with its raw errors if it had any."""
    m = machine(name, **dims)
    if errors is not None:
        m = m.with_errors(errors)
    return m
