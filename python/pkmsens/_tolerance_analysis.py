"""Tolerance analysis of a machine at poses (docs/math.md#tolerance-analysis): the worst case over
the tolerance box, the closed-form probabilities for normal errors, and the Monte Carlo on the
linear or the exact model (Machine.worst_case, Machine.probability, Machine.monte_carlo forward
here)."""

from __future__ import annotations

import warnings
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core, _joint, _mc_result, _progress, _workspace
from . import _validate as v
from ._error_map import _error_map
from ._mc_result import MonteCarloResult
from ._tolerance import Tolerances, WorstCase, _check_tol, check_stream
from ._typing import Poses, SeedLike

#: The default of the ``position`` / ``orientation`` thresholds of ``probability`` and
#: ``monte_carlo``: the machine's own (``Machine.default_thresholds``).
MACHINE_DEFAULT = "machine"

Threshold = float | None | Literal["machine"]


def worst_case(machine, p: Poses, tol: Tolerances) -> WorstCase:
    tol = _check_tol(tol)
    return WorstCase(**_core.worst_case(machine._core, p, *tol._args()))


def _thresholds(machine, position, orientation) -> tuple:
    dp, do = machine.default_thresholds
    return (
        dp if isinstance(position, str) and position == MACHINE_DEFAULT else position,
        do if isinstance(orientation, str) and orientation == MACHINE_DEFAULT else orientation,
    )


def probability(
    machine,
    p: Poses,
    tol: Tolerances,
    position: npt.ArrayLike | Threshold = MACHINE_DEFAULT,
    orientation: npt.ArrayLike | Threshold = MACHINE_DEFAULT,
    joint: bool = False,
) -> Any:
    if joint:
        position, orientation = _thresholds(machine, position, orientation)
        return joint_probability(machine, p, tol, position, orientation)
    tol = _check_tol(tol)
    P, single = v.poses(p)
    position, orientation = _thresholds(machine, position, orientation)
    # The core checks the distribution and that every threshold is finite and >= 0.
    tp = v.thresholds(position, "position")
    to = v.thresholds(orientation, "orientation")
    found = (None, None)
    if tp is not None or to is not None:  # one crossing: each asked probability computed once
        flat = [np.empty(0) if th is None else np.ascontiguousarray(th, dtype=float).ravel() for th in (tp, to)]
        found = _core.probabilities(machine._core, P, *tol._args(), *flat)
    out = []
    for th, res in zip((tp, to), found):
        res = np.full(len(P), np.nan) if th is None else res.reshape((len(P),) + th.shape)
        out.append(res[0] if single else res)
    if single:
        return tuple(float(r) if np.ndim(r) == 0 else r for r in out)
    return out[0], out[1]


def monte_carlo(
    machine,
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
    tol = _check_tol(tol)
    P, single = v.poses(p)
    # Types here; the values are checked by the core (MonteCarloOptions, docs/api/python.md#error-messages).
    n = v.integer(n, "n")
    seed = v.seed(seed, check_range=False)  # int, Generator (one draw), SeedSequence or None (fresh, recorded)
    first_sample = v.integer(first_sample, "first_sample")
    stream = tol.stream if stream is None else check_stream(stream)
    threads = v.integer(threads, "threads")
    bins = v.integer(bins, "bins")
    v.string(model, "model")
    position, orientation = _thresholds(machine, position, orientation)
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
        machine._core.inverse_kinematics(P)  # every pose reachable before any long run starts
    # One bar for the whole batch (n samples per pose), on a terminal only (see _progress).
    bar = _progress.bar(progress, n * len(P), f"Monte Carlo ({model})")
    callback = None
    if bar is not None:

        def callback(done, total, bar=bar):
            bar.update(done - bar.n)

    args = (*tol._args(), model, n, seed, threads, tp, to, bins, bool(keep_samples), callback)
    gaussian_shortcut = bool(gaussian_shortcut)
    tail = (gaussian_shortcut, ranges, first_sample, stream)
    # A batch builds one result a pose: the cyclic collector waits until they are all built.
    with _mc_result.collector_paused(not single):
        try:
            if single:
                states = [_core.monte_carlo(machine._core, P[0], *args, *tail).state]
            else:
                # One call for the batch: the set-up is shared and short runs go a pose per thread
                # (each result the same as its pose's own run); errors name the pose, "p[k]: ".
                states = _core.monte_carlo_batch(machine._core, P, *args, *tail)
        finally:
            if bar is not None:
                bar.close()
        results = []
        provenance = _mc_result._provenance(machine)  # once for the batch
        for k, state in enumerate(states):
            res = MonteCarloResult._from_state(
                state, model, P[k].copy(), tol, seed, bins, gaussian_shortcut, provenance, stream=stream
            )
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
                        stacklevel=v.caller_stacklevel(),
                    )
            results.append(res)
    return results[0] if single else results


def joint_probability(machine, p: Poses, tol: Tolerances, position: float, orientation: float) -> Any:
    tol = _check_tol(tol)
    if tol.distribution != "normal":
        raise ValueError(
            f"the closed-form joint probability needs distribution='normal', got {tol.distribution!r}; "
            "use check_specification (Monte Carlo) for other distributions"
        )
    eps_p = v.positive(position, "position")
    eps_o = v.positive(orientation, "orientation")
    P, single = v.poses(p)
    _workspace._warn_outside(machine, P)
    G = _error_map(machine, P, tol.parameters)
    sigma = np.asarray(tol.sigma, float)
    if not np.any(sigma > 0):
        out = np.ones(len(P))
    else:
        out = _joint.joint_probability(G[:, :3], G[:, 3:], sigma**2, eps_p, eps_o)
    return float(out[0]) if single else out
