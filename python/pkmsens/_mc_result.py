"""MonteCarloResult: the statistics of a Monte Carlo run, as plain data that pickles, and that
merges exactly: runs over disjoint sample ranges of one seed (``monte_carlo(...,
first_sample=k)``) merge to the statistics of one run over their union, bit for bit, in any
order (see docs/math.md#monte-carlo).

Every statistic is kept in an order-free form: integer counts (fine histogram, overflow,
count <= threshold), min and max, the lowest failed sample indices, and the exact sums of the
norms and of their squares (Python ints in units of 2**-1074, every double being an integer
multiple of it). mean and std are computed from the exact sums, correctly rounded:
mean = round(S1 / n), std = sqrt(round((S2 - S1**2 / n) / (n - 1))).
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import gc
import html
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from ._labels import pandas, same
from ._result import plain
from ._tolerance import Tolerances

MAX_FAILED_INDICES = 1000

# True in a context (a thread, a task) whose caller counts failed exact-model samples itself
# (allocate_tolerances' check): Machine.monte_carlo then does not warn about them. A context
# variable, not a warnings filter: warnings.catch_warnings changes the process-wide filter list
# and is not thread-safe (concurrent users can leave an "ignore" filter behind for good).
quiet_failed_samples: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "pkmsens_quiet_failed_samples", default=False
)
_UNIT_BITS = 1074  # exact sums are integers in units of 2**-1074
_MIN_HISTOGRAM_RANGE = 1e-250  # the core's smallest histogram range (mm or rad)


@dataclass(eq=False)
class NormData:
    """Order-free accumulators of one norm (|dp| in mm, or |dtheta| in rad)."""

    # The fine histogram on [0, range], F = fine_bins bins, stored sparse: the bins with a
    # count (ascending, uint32) and their counts (uint64); fine_counts gives it dense.
    fine_bins: int
    fine_index: np.ndarray
    fine_count: np.ndarray
    overflow: int  # norms > range
    count_le: int  # norms <= threshold (0 without a threshold)
    min: float
    max: float
    sum: int  # exact sum of the norms times 2**-e (e: _scale_exp of the range), units of 2**-1074
    sum_squares: int  # exact sum of the squared norms (each square rounded to double)

    @classmethod
    def _from_state(cls, state: tuple) -> NormData:
        """From a norm's part of the core's MonteCarloResult.state (fine_bins, fine_index, fine_count, overflow,
        count_le, min, max, and the two exact sums as little-endian bytes)."""
        fine_bins, index, count, overflow, count_le, lo, hi, s1, s2 = state
        return cls(
            fine_bins=fine_bins,
            fine_index=index,
            fine_count=count,
            overflow=overflow,
            count_le=count_le,
            min=lo,
            max=hi,
            sum=int.from_bytes(s1, "little"),
            sum_squares=int.from_bytes(s2, "little"),
        )

    @property
    def fine_counts(self) -> np.ndarray:
        """(F,) uint64: the fine histogram, dense."""
        dense = np.zeros(self.fine_bins, dtype=np.uint64)
        dense[self.fine_index] = self.fine_count
        return dense

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __eq__(self, other) -> bool:
        if not isinstance(other, NormData):
            return NotImplemented
        return (
            self.fine_bins == other.fine_bins
            and np.array_equal(self.fine_index, other.fine_index)
            and np.array_equal(self.fine_count, other.fine_count)
            and self.overflow == other.overflow
            and self.count_le == other.count_le
            and _same_float(self.min, other.min)
            and _same_float(self.max, other.max)
            and self.sum == other.sum
            and self.sum_squares == other.sum_squares
        )


def _same_float(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def _scale_exp(histogram_range: float) -> int:
    """The binary exponent of a histogram range (C++ std::ilogb): the exact sums hold the norms
    times 2**-e, so that their squares neither underflow nor overflow (NormStats::scale_exp)."""
    return math.frexp(histogram_range)[1] - 1


def _mean(s1: int, n: int) -> float:
    return s1 / (n << _UNIT_BITS) if n > 0 else math.nan


def _std(s1: int, s2: int, n: int) -> float:
    if n == 0:
        return math.nan
    if n == 1:
        return 0.0  # the sample std of a single sample is taken as 0 (never NaN)
    num = (n * s2 << _UNIT_BITS) - s1 * s1
    var = max(num, 0) / ((n * (n - 1)) << (2 * _UNIT_BITS))
    return math.sqrt(var)


def _quantile(d: NormData, n_ok: int, rng: float, q: float) -> float:
    """The fine-histogram quantile (as the C++ NormStats::quantile)."""
    if n_ok == 0:
        return math.nan
    if q == 0.0:
        return d.min
    if q == 1.0:
        return d.max
    target = q * n_ok
    w = rng / d.fine_bins
    cum = np.cumsum(d.fine_count).astype(np.float64)
    k = int(np.searchsorted(cum, target, side="left"))
    if k < len(cum):
        c = float(d.fine_count[k])
        before = cum[k] - c
        x = (float(d.fine_index[k]) + (target - before) / c) * w
        return min(max(x, d.min), d.max)
    if d.overflow == 0:
        return d.max
    total = cum[-1] if len(cum) else 0.0
    frac = min(1.0, max(0.0, (target - total) / d.overflow))
    return min(max(rng + frac * (d.max - rng), d.min), d.max)


def _normalize_ranges(ranges) -> tuple:
    out = []
    for a, b in sorted(ranges):
        if out and a < out[-1][1]:
            raise ValueError(
                f"cannot merge Monte Carlo runs whose sample ranges overlap: [{out[-1][0]}, {out[-1][1]}) "
                f"and [{a}, {b}); split a run into disjoint first_sample ranges"
            )
        if out and a == out[-1][1]:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return tuple(out)


@contextlib.contextmanager
def collector_paused(pause: bool = True) -> Iterator[None]:
    """Python's cyclic garbage collector paused while a batch builds its results (restored after,
    also on an error): the results hold no reference cycles, and each collection would traverse
    every result built so far, a cost that grows with the square of the batch (20 us a pose at
    10^4 poses)."""
    if not pause or not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


def _provenance(machine) -> tuple:
    """(name, dimensions {name: mm}, built-in raw errors or None) of the machine that ran a result
    (all None without a machine)."""
    if machine is None:
        return None, None, None
    dims = {str(k): float(x) for k, x in dict(machine.dimensions).items()}
    e = machine._errors_state() if hasattr(machine, "_errors_state") else None
    return str(machine.name), dims, None if e is None else np.array(e, dtype=np.float64)


def _tolerance_state(t) -> dict:
    return {
        "values": np.array(t.values),
        "distribution": t.distribution,
        "k_sigma": t.k_sigma,
        "parameters": t.parameters,
    }


def _differences(a: MonteCarloResult, r: MonteCarloResult) -> list:
    """What makes r a run of another analysis than a (empty when they may merge), one phrase each."""
    problems = []
    # The machine: name, dimensions, built-in raw errors (None: a result of an older pkmsens).
    if (a.machine is None) != (r.machine is None):
        problems.append(
            "one result records no machine (made by an older pkmsens), the other "
            f"{a.machine if a.machine is not None else r.machine!r}"
        )
    elif r.machine != a.machine:
        problems.append(f"machine {r.machine!r} != {a.machine!r}")
    elif r.dimensions != a.dimensions:
        da, dr = a.dimensions or {}, r.dimensions or {}

        def shown(x, y):  # short, unless that hides the difference
            f = (lambda z: f"{z:.10g}") if isinstance(x, float) and isinstance(y, float) else repr
            return (f(x), f(y)) if f(x) != f(y) else (repr(x), repr(y))

        diff = [
            "{} {} != {}".format(k, *shown(dr.get(k, "absent"), da.get(k, "absent")))
            for k in sorted(set(da) | set(dr))
            if dr.get(k) != da.get(k)
        ]
        problems.append("dimensions differ: " + ", ".join(diff) + " (mm)")
    ea, er = a.machine_errors, r.machine_errors
    if (ea is None) != (er is None):
        problems.append("the machine's raw errors differ: one machine has built-in raw errors, the other none")
    elif ea is not None and not np.array_equal(ea, er):
        problems.append("the machine's raw errors differ")
    if r.model != a.model:
        problems.append(f"model {r.model!r} != {a.model!r}")
    if r.gaussian_shortcut != a.gaussian_shortcut:
        problems.append(f"gaussian_shortcut {r.gaussian_shortcut!r} != {a.gaussian_shortcut!r}")
    if not np.array_equal(r.pose, a.pose):
        problems.append(f"pose {r.pose} != {a.pose}")
    same_tol = r.tolerances is a.tolerances or r.tolerances == a.tolerances
    ta, tr = (None, None) if same_tol else (_tolerance_state(a.tolerances), _tolerance_state(r.tolerances))
    for k in () if same_tol else ("distribution", "parameters", "k_sigma"):
        if tr[k] != ta[k]:
            problems.append(f"tolerances: {k} {tr[k]!r} != {ta[k]!r}")
    if not same_tol and ta["parameters"] == tr["parameters"] and not np.array_equal(ta["values"], tr["values"]):
        where = ""
        if ta["values"].shape == tr["values"].shape:
            j = int(np.argmax(ta["values"] != tr["values"]))
            label = getattr(a.tolerances, "labels", ())
            name = f", {label[j]}" if j < len(label) else ""
            where = f" (first at index {j}{name}: {float(tr['values'][j]):.10g} != {float(ta['values'][j]):.10g})"
        problems.append(f"tolerances: values differ{where}")
    for name in ("seed", "stream", "bins", "ranges"):
        if getattr(r, name) != getattr(a, name):
            problems.append(f"{name} {getattr(r, name)!r} != {getattr(a, name)!r}")
    if not all(_same_float(u, w) for u, w in zip(r.thresholds, a.thresholds)):
        problems.append(f"thresholds {r.thresholds} != {a.thresholds}")
    return problems


@dataclass(eq=False)
class MonteCarloResult:
    """Statistics of a Monte Carlo run at one pose (streamed in C++), as plain data.

    p_position, p_orientation: P(|dp| <= position), P(|dtheta| <= orientation) (NaN if no
    threshold was given), se_position, se_orientation their standard errors; mean, std:
    (position mm, orientation rad) of the norms; quantile(q) -> (position, orientation);
    histogram_position / histogram_orientation: (edges, density); samples: (n, 6) when kept
    (dp in mm, then the orientation error vector in rad); n_failed and failed_indices: samples
    of the exact model whose Newton solve failed (excluded from the statistics).

    The run covered samples [first_sample, first_sample + n) of the seed's stream
    (sample_ranges lists them; a merge of separate runs can have several). ``merge(a, b, ...)``
    combines runs over disjoint sample ranges into the statistics of one run over their union,
    bit for bit; ``to_dict()`` gives the fields as plain data; results pickle and compare equal
    after a round trip."""

    model: str
    pose: np.ndarray
    tolerances: object  # pkmsens.Tolerances
    seed: int
    first_sample: int
    n: int
    n_ok: int
    n_failed: int
    failed_indices: np.ndarray
    sample_ranges: tuple
    thresholds: tuple  # (position mm, orientation rad); NaN: none
    ranges: tuple  # histogram ranges [0, .] (mm, rad)
    bins: int
    gaussian_shortcut: bool
    position_data: NormData
    orientation_data: NormData
    threads: int
    cancelled: bool = False
    working_bytes: int = 0
    kept_samples: np.ndarray | None = field(default=None, repr=False)
    # Provenance: the machine the run sampled (None: a result made before pkmsens recorded it).
    machine: str | None = None  # the machine's name ("orthoglide", ...)
    dimensions: dict | None = None  # its dimensions {name: mm}
    machine_errors: np.ndarray | None = field(default=None, repr=False)  # its built-in raw errors (60,), if any
    stream: int = 1  # the random stream of the draws (Tolerances.stream); 1 for results made before there were two

    # ---- construction ----
    @classmethod
    def _from_state(
        cls,
        state: tuple,
        model: str,
        pose: np.ndarray,
        tol,
        seed: int,
        bins: int,
        gaussian_shortcut: bool,
        provenance: tuple = (None, None, None),
        stream: int = 1,
    ) -> MonteCarloResult:
        """From a core MonteCarloResult's state (one call into the core for all of it); pose is
        kept as given (the caller passes a copy); provenance: ``_provenance(machine)`` of the Machine
        that ran it (its name, dimensions and raw errors are recorded, so that merge can refuse runs
        of others), computed once for a batch (each result gets its own copies)."""
        name, dims, errors = provenance
        (first, n, n_ok, n_failed, failed, threads, cancelled, working_bytes, samples, thresholds, ranges, pos,
         ori) = state  # fmt: skip
        return cls(
            model=model,
            pose=pose,
            tolerances=tol,
            seed=seed,
            first_sample=first,
            n=n,
            n_ok=n_ok,
            n_failed=n_failed,
            failed_indices=failed,
            sample_ranges=((first, first + n),) if n else (),
            thresholds=thresholds,
            ranges=ranges,
            bins=bins,
            gaussian_shortcut=gaussian_shortcut,
            position_data=NormData._from_state(pos),
            orientation_data=NormData._from_state(ori),
            threads=threads,
            cancelled=cancelled,
            working_bytes=working_bytes,
            kept_samples=samples,
            machine=name,
            dimensions=None if dims is None else dict(dims),
            machine_errors=None if errors is None else errors.copy(),
            stream=stream,
        )

    #: The units of the fields (to_dict()["units"]).
    UNITS = {
        "pose": "mm",
        "thresholds": "(position mm, orientation rad)",
        "ranges": "(position mm, orientation rad)",
        "position_data": "mm (exact sums: integers in units of 2**-1074 times 2**scale of the range)",
        "orientation_data": "rad (exact sums: as position_data)",
        "kept_samples": "(dp mm, orientation error rad) per sample",
        "machine_errors": "mm, rad (RAW_PARAMETERS order)",
        "dimensions": "mm",
        "tolerances": "mm, rad",
        "working_bytes": "bytes",
    }
    # How a run was computed, not what it computed: left out of ==.
    _NOT_COMPARED = ("threads", "working_bytes")

    def to_dict(self) -> dict:
        """The fields as JSON data: ``json.dumps(r.to_dict(), allow_nan=False)`` works (arrays as lists,
        NaN as None, the exact sums as Python ints of any size, the tolerances as their constructor
        arguments), with "units" naming the unit of each field. ``from_dict`` inverts it, bit for bit.

        Returns
        -------
        dict

        Examples
        --------
        >>> import json, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> r = m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=1000, seed=1)
        >>> pkmsens.MonteCarloResult.from_dict(json.loads(json.dumps(r.to_dict(), allow_nan=False))) == r
        True
        """
        out = {}
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if isinstance(val, NormData):
                val = {k: plain(x) if k not in ("sum", "sum_squares") else int(x) for k, x in val.to_dict().items()}
            elif f.name == "tolerances":
                val = {
                    "values": plain(val.values),
                    "distribution": val.distribution,
                    "k_sigma": val.k_sigma,
                    "parameters": val.parameters,
                }
            elif f.name in ("thresholds", "ranges"):
                val = [None if math.isnan(x) else float(x) for x in val]
            else:
                val = plain(val)
            out[f.name] = val
        out["units"] = dict(self.UNITS)
        return out

    @classmethod
    def from_dict(cls, d: dict) -> MonteCarloResult:
        """The result whose ``to_dict()`` is d (also the numpy form of older pkmsens).

        Parameters
        ----------
        d : dict
            A ``to_dict()`` (or its JSON round trip).

        Returns
        -------
        MonteCarloResult
        """
        kw = {k: val for k, val in d.items() if k != "units"}
        t = kw["tolerances"]
        if isinstance(t, dict):
            t = dict(t, values=np.array(t["values"], dtype=np.float64))
            kw["tolerances"] = Tolerances(**t)

        def arr(x, dtype):
            return None if x is None else np.array(np.nan if x is None else x, dtype=dtype)

        kw["pose"] = arr(kw["pose"], np.float64)
        kw["failed_indices"] = np.array(kw["failed_indices"], dtype=np.int64).reshape(-1)
        if kw.get("kept_samples") is not None:
            kw["kept_samples"] = np.array(kw["kept_samples"], dtype=np.float64).reshape(-1, 6)
        if kw.get("machine_errors") is not None:
            kw["machine_errors"] = np.array(kw["machine_errors"], dtype=np.float64)
        kw["sample_ranges"] = tuple(tuple(int(x) for x in r) for r in kw["sample_ranges"])
        for k in ("thresholds", "ranges"):
            kw[k] = tuple(math.nan if x is None else float(x) for x in kw[k])
        for k in ("position_data", "orientation_data"):
            if isinstance(kw[k], dict):
                nd = dict(kw[k])
                nd["fine_index"] = np.array(nd["fine_index"], dtype=np.uint32).reshape(-1)
                nd["fine_count"] = np.array(nd["fine_count"], dtype=np.uint64).reshape(-1)
                for key in ("min", "max"):
                    nd[key] = math.nan if nd[key] is None else float(nd[key])
                kw[k] = NormData(**nd)
        return cls(**kw)

    def __eq__(self, other) -> bool:
        """Equal statistics and inputs (machine, pose, tolerances, model, seed, sample ranges,
        thresholds, histogram): not how the run was computed (threads, working_bytes)."""
        if not isinstance(other, MonteCarloResult):
            return NotImplemented
        for f in dataclasses.fields(self):
            if f.name in self._NOT_COMPARED:
                continue
            x, y = getattr(self, f.name), getattr(other, f.name)
            if f.name == "tolerances":  # by what they sample (not how they were given)
                if not (x is y or same(_tolerance_state(x), _tolerance_state(y))):
                    return False
            elif isinstance(x, NormData) or isinstance(y, NormData):
                if x != y:
                    return False
            elif f.name == "thresholds":
                if not all(_same_float(u, w) for u, w in zip(x, y)):
                    return False
            elif not same(x, y):
                return False
        return True

    __hash__ = None

    @property
    def has_histogram(self) -> bool:
        """False for a result moved back without its fine histogram
        (``pkmsens.distributed.monte_carlo(..., histogram=False)``): quantile, histogram_* and
        merge then raise; every other statistic is there."""
        return self.position_data.fine_bins > 0

    def without_histogram(self) -> MonteCarloResult:
        """A copy without the fine histograms (a few hundred bytes instead of up to 0.2 MB): p_*, se_*,
        mean, std, max and overflow stay exact; quantile, histogram_* and merge raise ValueError.

        Returns
        -------
        MonteCarloResult

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> r = m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=1000, seed=1)
        >>> s = r.without_histogram()
        >>> s.has_histogram, s.mean == r.mean
        (False, True)
        """

        def strip(d: NormData) -> NormData:
            empty_i, empty_c = np.zeros(0, np.uint32), np.zeros(0, np.uint64)
            return dataclasses.replace(d, fine_bins=0, fine_index=empty_i, fine_count=empty_c)

        return dataclasses.replace(
            self, position_data=strip(self.position_data), orientation_data=strip(self.orientation_data)
        )

    def _need_histogram(self, what: str) -> None:
        if not self.has_histogram:
            raise ValueError(
                f"{what} needs the fine histogram, which this result does not carry "
                "(pkmsens.distributed.monte_carlo(..., histogram=False)); run it with histogram=True"
            )

    # ---- merge ----
    @classmethod
    def merge(cls, *results: MonteCarloResult) -> MonteCarloResult:
        """One result from runs of the same analysis over disjoint sample ranges: the statistics are
        bit-identical to those of one run over the union, whatever the split and the order. Kept
        samples are concatenated when every run kept them and the union is one range.

        Parameters
        ----------
        *results : MonteCarloResult
            Runs of one analysis (machine, its dimensions and raw errors, pose, tolerances, model and
            gaussian_shortcut, seed, thresholds, bins, histogram ranges) over disjoint ``first_sample``
            ranges (or one list of them).

        Returns
        -------
        MonteCarloResult

        Raises
        ------
        ValueError
            Runs of different analyses, or overlapping sample ranges (the message names what differs),
            or a result without its histogram.
        TypeError
            Something else than a MonteCarloResult.

        Examples
        --------
        >>> import pkmsens
        >>> m, t = pkmsens.Orthoglide(), pkmsens.Tolerances()
        >>> a = m.monte_carlo(m.Q2, t, n=500, seed=3, histogram_range=(0.6, 0.006))
        >>> b = m.monte_carlo(m.Q2, t, n=500, seed=3, histogram_range=(0.6, 0.006), first_sample=500)
        >>> pkmsens.MonteCarloResult.merge(a, b) == m.monte_carlo(m.Q2, t, n=1000, seed=3, histogram_range=(0.6, 0.006))
        True
        """
        if len(results) == 1 and isinstance(results[0], (list, tuple)):
            results = tuple(results[0])
        if not results:
            raise ValueError("merge needs at least one MonteCarloResult")
        for r in results:
            if not isinstance(r, MonteCarloResult):
                raise TypeError(f"merge takes MonteCarloResult objects, got {type(r).__name__}")
        a = results[0]
        for r in results:
            r._need_histogram("merge")
        for i, r in enumerate(results[1:], start=1):
            problems = _differences(a, r)
            if problems:
                raise ValueError(
                    f"cannot merge Monte Carlo runs of different analyses (results[0] and results[{i}]): "
                    + "; ".join(problems)
                    + "; only runs of one analysis over disjoint first_sample ranges of one seed merge"
                )
        ranges = _normalize_ranges([rg for r in results for rg in r.sample_ranges])
        failed = np.sort(np.concatenate([r.failed_indices for r in results]))[:MAX_FAILED_INDICES]

        def norm(attr):
            ds = [getattr(r, attr) for r in results]
            # The union of the sparse histograms, counts added exactly (uint64): the entries
            # sorted by bin, then the counts of equal bins summed.
            idx = np.concatenate([d.fine_index for d in ds])
            cnt = np.concatenate([d.fine_count for d in ds]).astype(np.uint64, copy=False)
            order = np.argsort(idx, kind="stable")
            idx = idx[order]
            if len(idx):
                starts = np.flatnonzero(np.concatenate(([True], idx[1:] != idx[:-1])))
                index, count = idx[starts], np.add.reduceat(cnt[order], starts)
            else:
                index, count = idx, cnt
            return NormData(
                fine_bins=ds[0].fine_bins,
                fine_index=index.astype(np.uint32),
                fine_count=count,
                overflow=sum(d.overflow for d in ds),
                count_le=sum(d.count_le for d in ds),
                min=min(d.min for d in ds),
                max=max(d.max for d in ds),
                sum=sum(d.sum for d in ds),
                sum_squares=sum(d.sum_squares for d in ds),
            )

        kept = None
        if len(ranges) == 1 and all(r.kept_samples is not None for r in results):
            kept = np.concatenate(
                [r.kept_samples for r in sorted(results, key=lambda r: r.first_sample) if r.n > 0], axis=0
            )
        return cls(
            model=a.model,
            pose=a.pose.copy(),
            tolerances=a.tolerances,
            seed=a.seed,
            first_sample=ranges[0][0] if ranges else a.first_sample,
            n=sum(r.n for r in results),
            n_ok=sum(r.n_ok for r in results),
            n_failed=sum(r.n_failed for r in results),
            failed_indices=failed,
            sample_ranges=ranges,
            thresholds=a.thresholds,
            ranges=a.ranges,
            bins=a.bins,
            gaussian_shortcut=a.gaussian_shortcut,
            position_data=norm("position_data"),
            orientation_data=norm("orientation_data"),
            threads=max(r.threads for r in results),
            cancelled=any(r.cancelled for r in results),
            working_bytes=max(r.working_bytes for r in results),
            kept_samples=kept,
            machine=a.machine,
            dimensions=None if a.dimensions is None else dict(a.dimensions),
            machine_errors=None if a.machine_errors is None else a.machine_errors.copy(),
            stream=a.stream,
        )

    # ---- statistics (computed from the order-free data) ----
    def _p(self, d: NormData, thr: float) -> float:
        return math.nan if math.isnan(thr) or self.n_ok == 0 else d.count_le / self.n_ok

    def _se(self, p: float) -> float:
        return math.nan if math.isnan(p) else math.sqrt(p * (1 - p) / self.n_ok)

    @property
    def p_position(self) -> float:
        return self._p(self.position_data, self.thresholds[0])

    @property
    def p_orientation(self) -> float:
        return self._p(self.orientation_data, self.thresholds[1])

    @property
    def se_position(self) -> float:
        return self._se(self.p_position)

    @property
    def se_orientation(self) -> float:
        return self._se(self.p_orientation)

    @property
    def mean(self) -> tuple:
        """(position mm, orientation rad): mean of the norms (correctly rounded from exact sums)."""
        ep, eo = (_scale_exp(r) for r in self.ranges)
        return (
            math.ldexp(_mean(self.position_data.sum, self.n_ok), ep),
            math.ldexp(_mean(self.orientation_data.sum, self.n_ok), eo),
        )

    @property
    def std(self) -> tuple:
        """(position mm, orientation rad): sample standard deviation of the norms (0 for one sample)."""
        ep, eo = (_scale_exp(r) for r in self.ranges)
        return (
            math.ldexp(_std(self.position_data.sum, self.position_data.sum_squares, self.n_ok), ep),
            math.ldexp(_std(self.orientation_data.sum, self.orientation_data.sum_squares, self.n_ok), eo),
        )

    @property
    def max(self) -> tuple:
        return (self.position_data.max, self.orientation_data.max) if self.n_ok else (math.nan, math.nan)

    @property
    def overflow(self) -> tuple:
        return (self.position_data.overflow, self.orientation_data.overflow)

    def _histogram(self, d: NormData, rng: float):
        self._need_histogram("the histogram")
        edges = rng * (np.arange(self.bins + 1) / self.bins)
        edges[-1] = rng
        coarse = np.zeros(self.bins, dtype=np.uint64)
        np.add.at(coarse, d.fine_index // (d.fine_bins // self.bins), d.fine_count)
        counts = coarse.astype(np.float64)
        dens = counts / (self.n_ok * (rng / self.bins)) if self.n_ok else np.zeros(self.bins)
        return edges, dens

    @property
    def histogram_position(self) -> tuple[np.ndarray, np.ndarray]:
        """(edges (bins + 1,), density (bins,)) of |dp| on [0, range] (mm)."""
        return self._histogram(self.position_data, self.ranges[0])

    @property
    def histogram_orientation(self) -> tuple[np.ndarray, np.ndarray]:
        """(edges (bins + 1,), density (bins,)) of |dtheta| on [0, range] (rad)."""
        return self._histogram(self.orientation_data, self.ranges[1])

    @overload
    def quantile(self, q: float) -> tuple[float, float]: ...
    @overload
    def quantile(self, q: npt.ArrayLike) -> tuple[Any, Any]: ...
    def quantile(self, q: npt.ArrayLike) -> tuple[Any, Any]:
        """Quantiles of the error norms, from the fine histogram.

        Parameters
        ----------
        q : float or array_like
            Probabilities in [0, 1].

        Returns
        -------
        tuple
            (position mm, orientation rad): floats, or arrays of q's shape.

        Raises
        ------
        ValueError
            q outside [0, 1], a histogram that cannot resolve the quantiles (the message says which
            histogram_range to use), or a result without its histogram.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> r = m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=1000, seed=1)
        >>> qp, qo = r.quantile(1.0)
        >>> bool(qp == r.max[0])
        True
        """
        self._need_histogram("quantile")
        qa = np.asarray(q, dtype=float)
        if qa.dtype.kind not in "f" or not np.all((qa >= 0) & (qa <= 1)):
            raise ValueError(f"q must be in [0, 1], got {q!r}")
        if np.any((qa > 0) & (qa < 1)):
            for d, rng, what, unit in (
                (self.position_data, self.ranges[0], "position", "mm"),
                (self.orientation_data, self.ranges[1], "orientation", "rad"),
            ):
                # Every norm in one fine bin but not all equal: the histogram cannot order them,
                # and an interpolated quantile would be the bin's edge clamped to min or max.
                if self.n_ok and d.min < d.max and len(d.fine_index) <= 1 and d.overflow == 0:
                    fix = (
                        "run monte_carlo with histogram_range=(position mm, orientation rad) near the largest norms"
                        if d.max >= _MIN_HISTOGRAM_RANGE
                        else f"histogram ranges cannot go below {_MIN_HISTOGRAM_RANGE:g}: express the tolerances "
                        "in a larger unit (the linear model's statistics scale with them)"
                    )
                    raise ValueError(
                        f"quantile: every {what} norm ({d.min:.6g} to {d.max:.6g} {unit}) lies in one bin "
                        f"of width {rng / d.fine_bins:.6g} {unit} of the histogram on [0, {rng:.6g}] {unit}: "
                        f"it cannot resolve their quantiles; {fix}"
                    )
        fp = np.vectorize(lambda x: _quantile(self.position_data, self.n_ok, self.ranges[0], x), otypes=[float])
        fo = np.vectorize(lambda x: _quantile(self.orientation_data, self.n_ok, self.ranges[1], x), otypes=[float])
        return fp(qa)[()], fo(qa)[()]

    @property
    def samples(self) -> np.ndarray:
        """(n, 6) kept samples (row j = sample first_sample + j; NaN rows for failed samples)."""
        if self.kept_samples is None:
            raise ValueError("samples were not kept: run monte_carlo(..., keep_samples=True)")
        return self.kept_samples

    def _shown(self) -> list[tuple[str, str]]:
        mp, mo = self.mean
        sp, so = self.std
        return [
            ("machine", repr(self.machine)),
            ("model", repr(self.model)),
            ("pose", "[" + ", ".join(f"{x:.4g}" for x in self.pose) + "]"),
            ("n", str(self.n)),
            ("seed", str(self.seed)),
            ("p_position", f"{self.p_position:.4f}+-{self.se_position:.4f}"),
            ("p_orientation", f"{self.p_orientation:.4f}+-{self.se_orientation:.4f}"),
            ("mean", f"({mp:.4g} mm, {mo:.4g} rad)"),
            ("std", f"({sp:.4g} mm, {so:.4g} rad)"),
            ("n_failed", str(self.n_failed)),
        ]

    def __repr__(self):
        return "MonteCarloResult(" + ", ".join(f"{k}={s}" for k, s in self._shown()) + ")"

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{html.escape(s)}</td></tr>"
            for k, s in self._shown()
        )
        return f"<table><caption>MonteCarloResult</caption>{rows}</table>"

    def to_dataframe(self) -> Any:
        """The statistics as a one-row DataFrame: n, n_ok, n_failed, seed, p_position, se_position,
        p_orientation, se_orientation, the mean, std and max of |dp| (mm) and |dtheta| (rad), the
        thresholds (mm, rad).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = pandas()
        (mp, mo), (sp, so), (xp, xo) = self.mean, self.std, self.max
        row = {
            "machine": self.machine,
            "model": self.model,
            "n": self.n,
            "n_ok": self.n_ok,
            "n_failed": self.n_failed,
            "seed": self.seed,
            "p_position": self.p_position,
            "se_position": self.se_position,
            "p_orientation": self.p_orientation,
            "se_orientation": self.se_orientation,
            "mean_position_mm": mp,
            "mean_orientation_rad": mo,
            "std_position_mm": sp,
            "std_orientation_rad": so,
            "max_position_mm": xp,
            "max_orientation_rad": xo,
            "threshold_position_mm": self.thresholds[0],
            "threshold_orientation_rad": self.thresholds[1],
        }
        return pd.DataFrame([row])
