"""The machines: a pure-Python face over the C++ core (pkmsens._core)."""

from __future__ import annotations

import dataclasses
import functools
import warnings
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from . import _core, _labels, _mc_result, _progress
from . import _validate as v
from ._calibration import CalibrationMixin
from ._synthesis import SynthesisMixin
from ._tolerance import MonteCarloResult, Tolerances, WorstCase, _check_tol, _warn_large_angles
from ._typing import Array, Array1, Array2, Array3, Point, Pose, PoseBatch, Poses
from ._workspace import WorkspaceMixin


def _unbatch(out):
    """The result for the single pose of a batch of one: index 0 of every batched array (arrays,
    tuples of them or a dataclass of them); 0-d results become Python floats."""

    def first(a):
        x = a[0]
        return float(x) if np.ndim(x) == 0 else x

    if isinstance(out, tuple):
        return tuple(first(a) for a in out)
    if dataclasses.is_dataclass(out):
        return dataclasses.replace(out, **{f.name: first(getattr(out, f.name)) for f in dataclasses.fields(out)})
    return first(out)


def _batched(name: str = "p"):
    """The one decorator of the pose-batched methods: the pose argument (one pose (3,) or a
    batch (N, 3)) reaches the method as a C-contiguous float64 (N, 3) array, the method returns
    the core's batched result (leading N axis), and for one pose the N axis is removed."""

    def decorate(method):
        @functools.wraps(method)
        def wrapper(self, p, *args, **kwargs):
            P, single = v.poses(p, name)
            out = method(self, P, *args, **kwargs)
            return _unbatch(out) if single else out

        return wrapper

    return decorate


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


@dataclass(frozen=True, eq=False)
class DvmResult(_labels.ArrayEq):
    """Differential vector method at a pose (docs/math.md#closed-forms); a batch adds a leading N axis.

    J (3, 33): delta p = J eps_q (closed form); J_theta (3, 18): delta theta = J_tt eps_theta;
    J_pp (3, 21) = F^-1 G; J_ptheta (3, 18) = F^-1 H J_tt; J_raw, J_theta_raw (3, 60): the
    same maps on the 60 raw errors, from the generated linearisation of the exact model.
    """

    J: np.ndarray
    J_theta: np.ndarray
    J_pp: np.ndarray
    J_ptheta: np.ndarray
    J_raw: np.ndarray
    J_theta_raw: np.ndarray

    def to_dataframe(self, matrix: str = "J_raw") -> Any:
        """One of the matrices (J, J_theta, J_pp, J_ptheta, J_raw, J_theta_raw) with labelled rows
        (p_x.. or theta_x..) and parameter columns (needs pandas); a batch has a (pose, row) index."""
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


class Machine(SynthesisMixin, WorkspaceMixin, CalibrationMixin):
    """A 3-DOF Delta-linear machine with given dimensions (mm).

    Every pose argument accepts one pose (3,) or a batch (N, 3); a batch adds a leading N
    axis to every result and runs in C++ with the GIL released. Lengths are mm, angles rad.
    """

    _machine_name: str = ""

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
        self._info = info
        self._dims = self._core.dims
        self._points = {k: np.array(p, dtype=float) for k, p in info["points"].items()}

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
        """Named points of the workspace (from the machine file), (3,) each, mm."""
        return {k: Point(p.copy()) for k, p in self._points.items()}

    @property
    def workspace(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) corners of the workspace's bounding box (a box workspace is exactly that)."""
        ws = self._info["workspace"]
        return np.array(ws["lo"], dtype=float), np.array(ws["hi"], dtype=float)

    @property
    def workspace_info(self) -> dict:
        """Type ('box' or 'cylinder'), bounds and radius of the workspace."""
        return dict(self._info["workspace"])

    @property
    def leg_frames(self) -> np.ndarray:
        """(3, 3, 3): R_i, leg frame to base frame."""
        return np.array(self._core.leg_frames)

    def point(self, name: str) -> Point:
        """The named point ``name`` of the workspace (3,) in mm (a copy); ValueError naming the
        available points for any other name. Each point is also an attribute (``m.Q2``)."""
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

    def __repr__(self):
        dims = ", ".join(f"{k}={val:g}" for k, val in self._dims.items())
        return f"{type(self).__name__}({dims})"

    # ---- pickling and equality: a machine is its name, dimensions and errors ------------------
    def _errors_state(self):
        errors = getattr(self, "_errors", None)
        return None if errors is None else np.array(errors, dtype=float)

    def __reduce__(self):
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
    @_batched("rho")
    def forward_kinematics(self, rho: Poses) -> Array:
        """Platform position (3,) mm for joint coordinates rho (3,) mm (the machine's working branch)."""
        return self._core.forward_kinematics(rho)

    @overload
    def inverse_kinematics(self, p: Pose) -> Array1: ...
    @overload
    def inverse_kinematics(self, p: PoseBatch) -> Array2: ...
    @overload
    def inverse_kinematics(self, p: Poses) -> Array: ...
    @_batched()
    def inverse_kinematics(self, p: Poses) -> Array:
        """Joint coordinates rho (3,) mm of pose p (mm); ValueError if unreachable."""
        return self._core.inverse_kinematics(p)

    @overload
    def velocity_transmission_factors(self, p: Pose) -> Array1: ...
    @overload
    def velocity_transmission_factors(self, p: PoseBatch) -> Array2: ...
    @overload
    def velocity_transmission_factors(self, p: Poses) -> Array: ...
    @_batched()
    def velocity_transmission_factors(self, p: Poses) -> Array:
        """Singular values of dP/drho (3,), descending (mm/mm)."""
        return self._core.velocity_transmission_factors(p)

    # ---- sensitivity -----------------------------------------------------------------------
    @overload
    def linkage_sensitivity(self, p: Pose) -> Array2: ...
    @overload
    def linkage_sensitivity(self, p: PoseBatch) -> Array3: ...
    @overload
    def linkage_sensitivity(self, p: Poses) -> Array: ...
    @_batched()
    def linkage_sensitivity(self, p: Poses) -> Array:
        """C = -A^-1 B (3, 18) of the linkage method; columns LINKAGE_PARAMETERS."""
        return self._core.linkage_sensitivity(p)

    @_batched()
    def dvm(self, p: Poses) -> DvmResult:
        """Differential vector method: J, J_theta, J_pp, J_ptheta, J_raw, J_theta_raw."""
        return DvmResult(**self._core.dvm(p))

    @overload
    def raw_jacobian(self, p: Pose) -> Array2: ...
    @overload
    def raw_jacobian(self, p: PoseBatch) -> Array3: ...
    @overload
    def raw_jacobian(self, p: Poses) -> Array: ...
    @_batched()
    def raw_jacobian(self, p: Poses) -> Array:
        """(6, 60): rows J_raw (mm per mm or rad) then J_theta_raw (rad per mm or rad), from the
        generated linearisation."""
        return self._core.raw_jacobian(p)

    @overload
    def mu(self, p: Pose) -> Array1: ...
    @overload
    def mu(self, p: PoseBatch) -> Array2: ...
    @overload
    def mu(self, p: Poses) -> Array: ...
    @_batched()
    def mu(self, p: Poses) -> Array:
        """Position sensitivity indices mu_k (11,), k over POSITION_PARAMETERS of one leg."""
        return self._core.mu(p)

    @overload
    def nu(self, p: Pose) -> Array1: ...
    @overload
    def nu(self, p: PoseBatch) -> Array2: ...
    @overload
    def nu(self, p: Poses) -> Array: ...
    @_batched()
    def nu(self, p: Poses) -> Array:
        """Orientation sensitivity indices nu_r (6,) (rad per unit error), via the paper's Q_r."""
        return self._core.nu(p)

    @overload
    def nu_small_angle(self, p: Pose) -> Array1: ...
    @overload
    def nu_small_angle(self, p: PoseBatch) -> Array2: ...
    @overload
    def nu_small_angle(self, p: Poses) -> Array: ...
    @_batched()
    def nu_small_angle(self, p: Poses) -> Array:
        """sqrt(nu_x^2 + nu_y^2 + nu_z^2) (6,), the small-angle form of nu."""
        return self._core.nu_small_angle(p)

    @overload
    def pose_error(self, p: Pose, errors: npt.ArrayLike) -> tuple[Array1, Array1]: ...
    @overload
    def pose_error(self, p: PoseBatch, errors: npt.ArrayLike) -> tuple[Array2, Array2]: ...
    @overload
    def pose_error(self, p: Poses, errors: npt.ArrayLike) -> tuple[Array, Array]: ...
    @_batched()
    def pose_error(self, p: Poses, errors: npt.ArrayLike) -> tuple[Array, Array]:
        """Exact pose error (dp (3,) mm, theta (3,) rad) for raw errors (60,) in RAW_PARAMETERS
        order (mm and rad), by Newton on the exact closure; errors may be (N, 60) with a batch of p."""
        E, _ = v.poses(errors, "errors", width=60)
        _warn_large_angles(E, "errors")
        if E.shape[0] not in (1, p.shape[0]):
            raise ValueError(f"errors must have shape (60,) or ({p.shape[0]}, 60), got {E.shape}")
        dp, theta = self._core.pose_error(p, E)
        return dp, theta

    # ---- tolerance analysis -----------------------------------------------------------------
    @_batched()
    def worst_case(self, p: Poses, tol: Tolerances) -> WorstCase:
        """Exact worst-case |dp| (mm) and |dtheta| (rad) over the tolerance box of tol, with the
        two cheap bounds (docs/math.md#worst-case)."""
        tol = _check_tol(tol)
        return WorstCase(**_core.worst_case(self._core, p, *tol._args()))

    @overload
    def probability(
        self, p: Pose, tol: Tolerances, position: float | None = ..., orientation: float | None = ...
    ) -> tuple[float, float]: ...
    @overload
    def probability(
        self, p: PoseBatch, tol: Tolerances, position: float | None = ..., orientation: float | None = ...
    ) -> tuple[Array1, Array1]: ...
    @overload
    def probability(
        self, p: Poses, tol: Tolerances, position: npt.ArrayLike | None = ..., orientation: npt.ArrayLike | None = ...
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
        position: npt.ArrayLike | None = 0.3,
        orientation: npt.ArrayLike | None = np.deg2rad(0.25),
        joint: bool = False,
    ) -> Any:
        """Closed-form (P(|dp| <= position), P(|dtheta| <= orientation)) for normal errors on
        the linear model: generalized chi-square CDFs (thresholds in mm and rad).

        A threshold may be an array (the result has the threshold's shape after the pose axis of
        a batch) or None (that probability is NaN, as in monte_carlo). joint=True: instead the
        one probability P(|dp| <= position and |dtheta| <= orientation) (both thresholds scalars;
        a float, or (N,) for a batch; docs/math.md#joint-probability)."""
        if joint:
            return self.joint_probability(p, tol, position, orientation)
        tol = _check_tol(tol)
        P, single = v.poses(p)
        # The core checks the distribution and that every threshold is finite and >= 0.
        tp = v.thresholds(position, "position")
        to = v.thresholds(orientation, "orientation")
        out = []
        for col, th in ((0, tp), (1, to)):
            if th is None:
                res = np.full(len(P), np.nan)
            else:
                res = np.stack(
                    [
                        _core.probability(
                            self._core, P, *tol._args(), float(x) if col == 0 else 0.0, float(x) if col == 1 else 0.0
                        )[:, col]
                        for x in th.ravel()
                    ],
                    axis=-1,
                )
                res = res.reshape((len(P),) + th.shape)
            out.append(res[0] if single else res)
        if single:
            return tuple(float(r) if np.ndim(r) == 0 else r for r in out)
        return out[0], out[1]

    @overload
    def monte_carlo(
        self,
        p: Pose,
        tol: Tolerances,
        n: int = ...,
        seed: int = ...,
        threads: int = ...,
        model: str = ...,
        position: float | None = ...,
        orientation: float | None = ...,
        bins: int = ...,
        keep_samples: bool = ...,
        progress: bool = ...,
        gaussian_shortcut: bool = ...,
        histogram_range: tuple[float, float] | None = ...,
        first_sample: int = ...,
    ) -> MonteCarloResult: ...
    @overload
    def monte_carlo(
        self,
        p: PoseBatch,
        tol: Tolerances,
        n: int = ...,
        seed: int = ...,
        threads: int = ...,
        model: str = ...,
        position: float | None = ...,
        orientation: float | None = ...,
        bins: int = ...,
        keep_samples: bool = ...,
        progress: bool = ...,
        gaussian_shortcut: bool = ...,
        histogram_range: tuple[float, float] | None = ...,
        first_sample: int = ...,
    ) -> list[MonteCarloResult]: ...
    @overload
    def monte_carlo(
        self,
        p: Poses,
        tol: Tolerances,
        n: int = ...,
        seed: int = ...,
        threads: int = ...,
        model: str = ...,
        position: float | None = ...,
        orientation: float | None = ...,
        bins: int = ...,
        keep_samples: bool = ...,
        progress: bool = ...,
        gaussian_shortcut: bool = ...,
        histogram_range: tuple[float, float] | None = ...,
        first_sample: int = ...,
    ) -> MonteCarloResult | list[MonteCarloResult]: ...
    def monte_carlo(
        self,
        p: Poses,
        tol: Tolerances,
        n: int = 1_000_000,
        seed: int = 0,
        threads: int = 0,
        model: str = "linear",
        position: float | None = 0.3,
        orientation: float | None = np.deg2rad(0.25),
        bins: int = 200,
        keep_samples: bool = False,
        progress: bool = False,
        gaussian_shortcut: bool = True,
        histogram_range: tuple[float, float] | None = None,
        first_sample: int = 0,
    ) -> MonteCarloResult | list[MonteCarloResult]:
        """Monte Carlo of the pose error at p for errors drawn from tol.

        model: "linear" (J_raw / J_theta_raw, or J / J_theta for paper parameters) or "exact"
        (a Newton solve of the exact closure per sample; raw parameters only). Thresholds
        position (mm) and orientation (rad) may be None. Same seed -> bit-identical results
        for any thread count (threads=0: the PKMSENS_NUM_THREADS
        environment variable if set, else the CPUs this process may use, sched_getaffinity).
        progress=True shows a progress bar;
        Ctrl-C stops the run (KeyboardInterrupt). For normal errors on the linear model the
        exact 6-D Gaussian shortcut is used unless gaussian_shortcut=False (then 60 draws per
        sample, as for the other distributions). histogram_range=(position mm, orientation rad)
        fixes the histogram ranges [0, .] (default: chosen automatically, see README). A batch
        of poses returns a list of results. first_sample=k evaluates samples [k, k + n) of the
        seed's stream: runs over disjoint ranges merge (MonteCarloResult.merge) to statistics
        bit-identical to one run over their union."""
        tol = _check_tol(tol)
        P, single = v.poses(p)
        # Types here; the values are checked by the core (MonteCarloOptions, docs/api/python.md#error-messages).
        n = v.integer(n, "n")
        seed = v.integer(seed, "seed")
        first_sample = v.integer(first_sample, "first_sample")
        threads = v.integer(threads, "threads")
        bins = v.integer(bins, "bins")
        v.string(model, "model")
        tp = v.real(position, "position", allow_none=True)
        to = v.real(orientation, "orientation", allow_none=True)
        ranges = None
        if histogram_range is not None:
            if not isinstance(histogram_range, (tuple, list)) or len(histogram_range) != 2:
                raise TypeError("histogram_range must be a pair (position mm, orientation rad) or None")
            ranges = (
                v.real(histogram_range[0], "histogram_range[0]"),
                v.real(histogram_range[1], "histogram_range[1]"),
            )
        if not single:
            self._core.inverse_kinematics(P)  # every pose reachable before any long run starts
        # One bar for the whole batch (n samples per pose), on a terminal only (see _progress).
        bar = _progress.bar(progress, n * len(P), f"Monte Carlo ({model})")
        callback = None
        if bar is not None:

            def callback(done, total, bar=bar):
                bar.update(done - bar.n)

        args = (*tol._args(), model, n, seed, threads, tp, to, bins, bool(keep_samples), callback)
        gaussian_shortcut = bool(gaussian_shortcut)
        tail = (gaussian_shortcut, ranges, first_sample)
        try:
            if single:
                states = [_core.monte_carlo(self._core, P[0], *args, *tail).state]
            else:
                # One call for the batch: the set-up is shared and short runs go a pose per thread
                # (each result the same as its pose's own run); errors name the pose, "p[k]: ".
                states = _core.monte_carlo_batch(self._core, P, *args, *tail)
        finally:
            if bar is not None:
                bar.close()
        results = []
        for k, state in enumerate(states):
            res = MonteCarloResult._from_state(state, model, P[k].copy(), tol, seed, bins, gaussian_shortcut, self)
            if res.n_ok == 0 or res.n_failed:
                where = "" if single else f"p[{k}]: "
                if res.n_ok == 0:
                    why = "Newton did not converge" if model == "exact" else "non-finite output"
                    raise ValueError(
                        f"{where}every one of the {res.n} samples failed ({why}): "
                        f"the tolerances are too large for the {model} model at this pose"
                    )
                if not _mc_result.quiet_failed_samples.get():  # (allocate_tolerances' check counts them)
                    warnings.warn(
                        f"{where}{res.n_failed} of the {res.n} exact-model samples failed (Newton did not "
                        "converge) and are excluded from the statistics (see n_failed, failed_indices)",
                        UserWarning,
                        stacklevel=2,
                    )
            results.append(res)
        return results[0] if single else results


class Orthoglide(Machine):
    """The Orthoglide (docs/math.md#machine-model): L bar length, d parallelogram width, r = |P C_i|, a = |O A_i|
    (None: the start of the stroke that covers the workspace cube, a = r + L + 73.21)."""

    # Dimensions (mm) and named points (mm), set as read-only attributes by Machine.__init_subclass__.
    L: float
    d: float
    r: float
    a: float
    Q1: Point
    O: Point
    Q2: Point

    _machine_name = "orthoglide"

    def __init__(self, L: float = 310.58, d: float = 80.0, r: float = 31.0, a: float | None = None):
        super().__init__(L=L, d=d, r=r, a=a)


class LinearDelta(Machine):
    """The linear Delta / Kossel-type machine (docs/math.md#linear-delta): towers at 210, 330, 90 degrees with
    vertical guides; L rod length, R_a carriage-joint radius, r_e effector-joint radius
    (firmware delta_radius = R_a - r_e), d rod spacing (an assumption, not a firmware value)."""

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


def machine(name: str, **dims: float | None) -> Machine:
    """Any generated machine by name (see ``pkmsens.machines()``), with dimensions by keyword.

    The registered classes (Orthoglide, LinearDelta) are returned for their machines; a machine
    added by a user (a new file in machines/, regenerated and rebuilt) gets a Machine subclass
    named after its class_name."""
    infos = {m["name"]: m for m in _core.machines()}
    if not isinstance(name, str) or name not in infos:
        raise ValueError(f"unknown machine {name!r}; available: {', '.join(infos)}")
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
