"""Tolerance analysis on a Dask cluster: Monte Carlo runs, workspace maps and design sweeps.

Every function takes a ``dask.distributed`` Client (``client=``), or an address of a running
scheduler (``address="tcp://host:8786"``), or neither: then a LocalCluster of worker processes
is started for the call and closed after it. The work is cut into tasks (poses, chunks of poses,
designs), each task runs the single-process pkmsens code on a worker with one thread (the
processes are the parallelism), and the pieces are put back in order: the results are
bit-identical to the single-process calls (``m.worst_case(P, tol)``, ``m.monte_carlo(P, tol)``,
...), whatever the number of workers or the chunk sizes. ``progress=True`` shows Dask's own
progress bar (on a terminal only, as every bar of pkmsens).

Needs ``pip install pkmsens[dask]`` (dask and distributed). Machines, Tolerances and results
pickle, so anything pkmsens makes can be sent to a worker.

    >>> import pkmsens, pkmsens.distributed as pd_
    >>> with pd_.local_client(n_workers=2) as client:  # doctest: +SKIP
    ...     m = pkmsens.Orthoglide()
    ...     wc = pd_.worst_case_map(m, m.workspace_grid(21), pkmsens.Tolerances(), client=client)
"""

from __future__ import annotations

import contextlib
import inspect
import itertools
import logging
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _labels, _progress, _tolerance_analysis
from . import _validate as v
from ._machine import MACHINE_DEFAULT, Machine, Threshold, machine
from ._result import Result
from ._tolerance import Tolerances, WorstCase, _check_tol

log = logging.getLogger("pkmsens.distributed")

__all__ = [
    "local_client",
    "monte_carlo",
    "worst_case_map",
    "probability_map",
    "contributions_map",
    "design_sweep",
    "SweepResult",
    "check_workers",
    "WorkerError",
]


class WorkerError(RuntimeError):
    """A Dask worker cannot run the work: pkmsens is missing there, or another version, or it
    lacks a generated machine the work needs (found by ``check_workers`` before anything is sent)."""


def _distributed():
    from ._optional import require

    require("dask", "dask", "pkmsens.distributed")
    return require("distributed", "dask", "pkmsens.distributed")


@contextlib.contextmanager
def local_client(n_workers: int | None = None, threads_per_worker: int = 1, **cluster_kwargs: Any) -> Iterator:
    """A Client on a new LocalCluster of worker processes, closed on exit (a context manager).

    Parameters
    ----------
    n_workers : int or None, optional
        Worker processes; default the number of cores.
    threads_per_worker : int, optional
        Threads per worker (each task runs pkmsens with one thread).
    **cluster_kwargs : Any
        Further arguments of ``distributed.LocalCluster`` (processes=True, a free dashboard port
        and quiet logs by default).

    Yields
    ------
    distributed.Client

    Raises
    ------
    ImportError
        dask or distributed is not installed (``pip install "pkmsens[dask]"``).

    Examples
    --------
    >>> import pkmsens, pkmsens.distributed as pkd
    >>> with pkd.local_client(n_workers=2) as client:  # doctest: +SKIP
    ...     m = pkmsens.Orthoglide()
    ...     wc = pkd.worst_case_map(m, m.workspace_grid(5), pkmsens.Tolerances(), client=client)
    """
    distributed = _distributed()
    if n_workers is not None:
        n_workers = v.integer(n_workers, "n_workers", minimum=1)
    threads_per_worker = v.integer(threads_per_worker, "threads_per_worker", minimum=1)
    cluster_kwargs.setdefault("processes", True)
    cluster_kwargs.setdefault("dashboard_address", ":0")  # any free port: never a clash with a running cluster
    cluster_kwargs.setdefault("silence_logs", logging.WARNING)
    with distributed.LocalCluster(
        n_workers=n_workers, threads_per_worker=threads_per_worker, **cluster_kwargs
    ) as cluster:
        with distributed.Client(cluster) as client:
            yield client


@contextlib.contextmanager
def _client(client, address) -> Iterator:
    if client is not None and address is not None:
        raise ValueError("give client= or address=, not both")
    if client is not None:
        if not hasattr(client, "submit") or not hasattr(client, "gather"):
            raise TypeError(f"client must be a dask.distributed Client, got {type(client).__name__}")
        yield client
        return
    distributed = _distributed()
    if address is not None:
        if not isinstance(address, str) or not address:
            raise TypeError(f"address must be a scheduler address such as 'tcp://host:8786', got {address!r}")
        with distributed.Client(address) as c:
            yield c
        return
    with local_client() as c:
        yield c


def _worker_probe() -> dict:
    """What a worker has: pkmsens' version and machine names, or why it cannot import pkmsens.
    check_workers sends a copy of this function by value (it is rebuilt from its code, not
    imported by name, so it runs on a worker without pkmsens)."""
    try:
        import pkmsens as _p

        return {"version": str(_p.__version__), "machines": sorted(i["name"] for i in _p.machines())}
    except Exception as exc:  # a missing or broken pkmsens on that worker
        return {"error": f"{type(exc).__name__}: {exc}"}


def _by_value(func):
    """A copy of a module-level function that pickles by value (a function object with the same
    code, no module of its own), so a worker needs nothing to unpickle it."""
    import types

    copy = types.FunctionType(func.__code__, {"__builtins__": __builtins__}, func.__name__)
    copy.__qualname__ = f"<pkmsens worker check>.{func.__name__}"
    copy.__module__ = "__main__"
    return copy


def check_workers(client: Any, machines: Iterable[str | Machine] = ()) -> dict:
    """Checks every worker of a Dask client before work is sent: pkmsens importable, the same
    ``pkmsens.__version__`` as here, and each machine of ``machines`` generated there. Every
    function of this module calls it first (once per client, machines and set of workers). The
    probe is sent by value, so it runs on a worker without pkmsens.

    Parameters
    ----------
    client : distributed.Client
        The client whose workers are checked (``client.run`` on each).
    machines : iterable of str or Machine, optional
        The machines the work needs.

    Returns
    -------
    dict
        {worker address: {"version": str, "machines": [names]}}.

    Raises
    ------
    WorkerError
        Naming each worker without pkmsens, with another version, or without a machine, or a
        cluster without workers.

    Examples
    --------
    >>> import pkmsens.distributed as pkd
    >>> with pkd.local_client(n_workers=1) as client:  # doctest: +SKIP
    ...     info = pkd.check_workers(client, ["orthoglide"])
    """
    import pkmsens as _here

    needed = sorted({m if isinstance(m, str) else m.name for m in machines})
    try:
        infos = client.run(_by_value(_worker_probe))
    except Exception as exc:
        raise WorkerError(f"the Dask workers could not be checked: {type(exc).__name__}: {exc}") from None
    problems = []
    for addr, info in sorted(infos.items()):
        if "error" in info:
            problems.append(f"{addr}: pkmsens cannot be imported ({info['error']}); pip install pkmsens there")
            continue
        if info["version"] != _here.__version__:
            problems.append(f"{addr}: pkmsens {info['version']}, this client has {_here.__version__}")
        lacking = [n for n in needed if n not in info["machines"]]
        if lacking:
            problems.append(
                f"{addr}: no machine {', '.join(map(repr, lacking))} (it has {', '.join(info['machines'])}); "
                "install the same pkmsens build (with the same generated machines) on every worker"
            )
    if problems:
        raise WorkerError("Dask workers that cannot run this work:\n  " + "\n  ".join(problems))
    if not infos:
        raise WorkerError("the Dask cluster has no workers")
    return infos


def _check(client, machines) -> None:
    """check_workers once per client and set of machines (cached on the client object)."""
    key = tuple(sorted({m if isinstance(m, str) else m.name for m in machines}))
    try:
        workers = frozenset(client.scheduler_info()["workers"])
    except Exception:
        workers = None
    cache = getattr(client, "_pkmsens_checked", None)
    if cache is None:
        cache = set()
        try:
            client._pkmsens_checked = cache
        except Exception:  # a client that takes no attributes: checked every call
            pass
    if (key, workers) in cache and workers is not None:
        return
    check_workers(client, key)
    cache.add((key, workers))


def _run(client, func, tasks: list, progress: bool, desc: str) -> list:
    """Submits func(*task) for every task and gathers the results in order, with a tqdm.auto bar
    of the finished tasks (a widget in Jupyter) when progress is on (see pkmsens._progress)."""
    futures = [client.submit(func, *t, pure=False) for t in tasks]
    return _gather(client, futures, progress, desc)


def _gather(client, futures: list, progress: bool, desc: str) -> list:
    bar = _progress.bar(progress, len(futures), desc, unit="tasks")
    if bar is not None:
        distributed = _distributed()
        try:
            for _ in distributed.as_completed(futures):
                bar.update(1)
        finally:
            bar.close()
    return client.gather(futures)


def _poses(p) -> tuple[np.ndarray, bool]:
    return v.poses(p)


def _chunks(n: int, size: int) -> list[slice]:
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def _chunk_size(n: int, client, chunk_size) -> int:
    if chunk_size is not None:
        return v.integer(chunk_size, "chunk_size", minimum=1)
    try:
        workers = max(1, len(client.scheduler_info()["workers"]))
    except Exception:  # an old or unusual client: any size is correct
        workers = 2
    return max(1, -(-n // (4 * workers)))  # about 4 tasks per worker


def _stack(results: list, single: bool):
    """Concatenates the batch results of the chunks along the pose axis."""
    first = results[0]
    if isinstance(first, tuple):
        return tuple(_stack([r[i] for r in results], single) for i in range(len(first)))
    if isinstance(first, np.ndarray):
        out = np.concatenate(results, axis=0)
        return out[0] if single else out
    cls = type(first)
    values = {}
    for f in fields(cls):
        parts = [getattr(r, f.name) for r in results]
        if isinstance(parts[0], np.ndarray) and parts[0].ndim >= 1:
            a = np.concatenate(parts, axis=0)
            values[f.name] = a[0] if single else a
        else:
            values[f.name] = parts[0]
    if single:
        for k, a in values.items():
            if isinstance(a, np.ndarray) and a.ndim == 0:
                values[k] = float(a)
    return cls(**values)


# ---- tasks (module-level functions: they pickle by reference) --------------------------------------
def _task_worst_case(m: Machine, P: np.ndarray, tol: Tolerances) -> WorstCase:
    return m.worst_case(P, tol)


def _task_probability(m: Machine, P: np.ndarray, tol: Tolerances, position, orientation):
    return m.probability(P, tol, position=position, orientation=orientation)


def _task_contributions(m: Machine, P: np.ndarray, tol: Tolerances):
    return m.contributions(P, tol)


def _task_monte_carlo(m: Machine, pose: np.ndarray, tol: Tolerances, kwargs: dict):
    return m.monte_carlo(pose, tol, threads=1, **kwargs)


def _task_merge(histogram: bool, *parts):
    """The merge of one pose's partial runs, on a worker; without its fine histogram (the
    quantiles and histograms) unless histogram."""
    from ._mc_result import MonteCarloResult

    r = parts[0] if len(parts) == 1 else MonteCarloResult.merge(*parts)
    return r if histogram else r.without_histogram()


def _task_monte_carlo_part(m: Machine, pose: np.ndarray, tol: Tolerances, first: int, count: int, kwargs: dict):
    return m.monte_carlo(pose, tol, n=count, first_sample=first, threads=1, **kwargs)


# ---- workspace maps ---------------------------------------------------------------------------------
def worst_case_map(
    m: Machine,
    p: npt.ArrayLike,
    tol: Tolerances,
    *,
    client: Any = None,
    address: str | None = None,
    chunk_size: int | None = None,
    progress: bool = False,
) -> WorstCase:
    """``m.worst_case(p, tol)`` in chunks of poses on the cluster: the same WorstCase, bit-identical.

    Parameters
    ----------
    m : Machine
        The machine (it pickles to the workers).
    p : array_like
        One pose (3,) or a batch (N, 3), mm.
    tol : Tolerances
        The tolerances.
    client : distributed.Client or None, optional
        A Dask client; with neither client nor address, a LocalCluster is started for the call.
    address : str or None, optional
        The address of a running scheduler ("tcp://host:8786").
    chunk_size : int or None, optional
        Poses per task (default about 4 tasks per worker).
    progress : bool, optional
        A tqdm.auto bar of the finished tasks (a widget in Jupyter) when interactive.

    Returns
    -------
    WorstCase
        max |dp| (mm) and |dtheta| (rad) at each pose.

    Raises
    ------
    WorkerError
        A worker without pkmsens, with another version or without the machine (checked before
        anything is sent).
    ValueError
        Bad arguments (checked before anything is sent), or both client and address.
    TypeError
        client is not a Dask client.
    ImportError
        dask or distributed is not installed (``pip install "pkmsens[dask]"``).
    """
    tol = _check_tol(tol)
    P, single = _poses(p)
    m.inverse_kinematics(P)  # every pose reachable before anything is sent
    with _client(client, address) as c:
        _check(c, [m])
        size = _chunk_size(len(P), c, chunk_size)
        parts = _run(c, _task_worst_case, [(m, P[s], tol) for s in _chunks(len(P), size)], progress, "worst case")
    return _stack(parts, single)


def probability_map(
    m: Machine,
    p: npt.ArrayLike,
    tol: Tolerances,
    position: Threshold = MACHINE_DEFAULT,
    orientation: Threshold = MACHINE_DEFAULT,
    *,
    client: Any = None,
    address: str | None = None,
    chunk_size: int | None = None,
    progress: bool = False,
):
    """``m.probability(p, tol, position, orientation)`` in chunks of poses on the cluster:
    bit-identical.

    Parameters
    ----------
    m : Machine
        The machine (it pickles to the workers).
    p : array_like
        One pose (3,) or a batch (N, 3), mm.
    tol : Tolerances
        The tolerances.
    position : float, array_like, None or "machine", optional
        Threshold on |dp|, mm (default the machine's ``default_thresholds``).
    orientation : float, array_like, None or "machine", optional
        Threshold on |dtheta|, rad.
    client : distributed.Client or None, optional
        A Dask client; with neither client nor address, a LocalCluster is started for the call.
    address : str or None, optional
        The address of a running scheduler ("tcp://host:8786").
    chunk_size : int or None, optional
        Poses per task (default about 4 tasks per worker).
    progress : bool, optional
        A tqdm.auto bar of the finished tasks (a widget in Jupyter) when interactive.

    Returns
    -------
    tuple
        (P(|dp| <= position), P(|dtheta| <= orientation)) per pose.

    Raises
    ------
    WorkerError
        A worker without pkmsens, with another version or without the machine (checked before
        anything is sent).
    ValueError
        Bad arguments (checked before anything is sent), or both client and address.
    TypeError
        client is not a Dask client.
    ImportError
        dask or distributed is not installed (``pip install "pkmsens[dask]"``).
    """
    tol = _check_tol(tol)
    P, single = _poses(p)
    position, orientation = _tolerance_analysis._thresholds(m, position, orientation)  # "machine": m.default_thresholds
    m.probability(P[:1], tol, position=position, orientation=orientation)  # arguments checked here first
    m.inverse_kinematics(P)
    with _client(client, address) as c:
        _check(c, [m])
        size = _chunk_size(len(P), c, chunk_size)
        parts = _run(
            c,
            _task_probability,
            [(m, P[s], tol, position, orientation) for s in _chunks(len(P), size)],
            progress,
            "probability",
        )
    return _stack(parts, single)


def contributions_map(
    m: Machine,
    p: npt.ArrayLike,
    tol: Tolerances,
    *,
    client: Any = None,
    address: str | None = None,
    chunk_size: int | None = None,
    progress: bool = False,
):
    """``m.contributions(p, tol)`` in chunks of poses on the cluster: per-parameter shares of the
    variance and worst-case contributions (mm, rad) at each pose, bit-identical.

    Parameters
    ----------
    m : Machine
        The machine (it pickles to the workers).
    p : array_like
        One pose (3,) or a batch (N, 3), mm.
    tol : Tolerances
        The tolerances.
    client : distributed.Client or None, optional
        A Dask client; with neither client nor address, a LocalCluster is started for the call.
    address : str or None, optional
        The address of a running scheduler ("tcp://host:8786").
    chunk_size : int or None, optional
        Poses per task (default about 4 tasks per worker).
    progress : bool, optional
        A tqdm.auto bar of the finished tasks (a widget in Jupyter) when interactive.

    Returns
    -------
    Contributions

    Raises
    ------
    WorkerError
        A worker without pkmsens, with another version or without the machine (checked before
        anything is sent).
    ValueError
        Bad arguments (checked before anything is sent), or both client and address.
    TypeError
        client is not a Dask client.
    ImportError
        dask or distributed is not installed (``pip install "pkmsens[dask]"``).
    """
    if not hasattr(m, "contributions"):
        raise NotImplementedError("this pkmsens has no Machine.contributions")
    tol = _check_tol(tol)
    P, single = _poses(p)
    m.inverse_kinematics(P)
    with _client(client, address) as c:
        _check(c, [m])
        size = _chunk_size(len(P), c, chunk_size)
        parts = _run(c, _task_contributions, [(m, P[s], tol) for s in _chunks(len(P), size)], progress, "contributions")
    first = parts[0]
    values = {}
    for f in fields(type(first)):
        a = getattr(first, f.name)
        if isinstance(a, np.ndarray):
            cat = np.concatenate([getattr(r, f.name) for r in parts], axis=0)
            values[f.name] = cat[0] if single else cat
        else:
            values[f.name] = a
    return type(first)(**values)


# ---- Monte Carlo --------------------------------------------------------------------------------------
def _can_split_samples() -> bool:
    from . import MonteCarloResult

    return "first_sample" in inspect.signature(Machine.monte_carlo).parameters and callable(
        getattr(MonteCarloResult, "merge", None)
    )


def _regroup(parts: list, owner: list, count: int) -> list:
    """The merged result of each of the count poses from the partial runs parts, part j being
    of pose owner[j]: one pass over the parts (linear in their number, not poses x parts), and
    a pose with a single part keeps it as it is (merging one run gives the same statistics)."""
    from . import MonteCarloResult

    mine = [[] for _ in range(count)]
    for r, o in zip(parts, owner):
        mine[o].append(r)
    return [rs[0] if len(rs) == 1 else MonteCarloResult.merge(*rs) for rs in mine]


def monte_carlo(
    m: Machine,
    p: npt.ArrayLike,
    tol: Tolerances,
    n: int = 1_000_000,
    *,
    samples_per_task: int | None = None,
    histogram: bool = True,
    client: Any = None,
    address: str | None = None,
    progress: bool = False,
    **kwargs: Any,
):
    """``m.monte_carlo(p, tol, n=n, ...)`` on the cluster, split by poses and by samples: tasks of
    ``samples_per_task`` samples whose merge is bit-identical to the one-process run with the same
    seed. The parts of a pose are merged on a worker, so one result per pose comes back, with its
    fine histogram only when asked for.

    Parameters
    ----------
    m : Machine
        The machine (it pickles to the workers).
    p : array_like
        One pose (3,) or a batch (N, 3), mm.
    tol : Tolerances
        The tolerances.
    n : int, optional
        Samples per pose.
    samples_per_task : int or None, optional
        Default: n for one pose split in about 4 tasks per worker (at least 10,000 samples each).
    histogram : bool, optional
        Bring back the fine histograms (needed by quantile, histogram_* and merge; up to 0.2 MB a
        pose); False: every other statistic, exact, in a few hundred bytes
        (``MonteCarloResult.without_histogram``).
    client : distributed.Client or None, optional
        A Dask client; with neither client nor address, a LocalCluster is started for the call.
    address : str or None, optional
        The address of a running scheduler ("tcp://host:8786").
    progress : bool, optional
        A tqdm.auto bar of the finished tasks (a widget in Jupyter) when interactive.
    **kwargs : Any
        seed, model, position, orientation, bins, histogram_range, gaussian_shortcut, stream of
        ``Machine.monte_carlo`` (threads is 1 per task). seed=None draws one seed here, used by
        every task and recorded in the results.

    Returns
    -------
    MonteCarloResult or list of MonteCarloResult
        As ``m.monte_carlo``.

    Raises
    ------
    WorkerError
        A worker without pkmsens, with another version or without the machine (checked before
        anything is sent).
    ValueError
        Bad arguments (checked before anything is sent), or both client and address.
    TypeError
        client is not a Dask client.
    ImportError
        dask or distributed is not installed (``pip install "pkmsens[dask]"``).

    Examples
    --------
    >>> import pkmsens, pkmsens.distributed as pkd
    >>> m = pkmsens.Orthoglide()
    >>> with pkd.local_client(n_workers=2) as client:  # doctest: +SKIP
    ...     r = pkd.monte_carlo(m, m.Q2, pkmsens.Tolerances(), n=10**6, seed=1, client=client, histogram=False)
    """
    tol = _check_tol(tol)
    P, single = _poses(p)
    n = v.integer(n, "n", minimum=1)
    if not isinstance(histogram, bool):
        raise TypeError(f"histogram must be True or False, got {type(histogram).__name__}")
    # One seed for every task (None: drawn here once, recorded in the results).
    kwargs["seed"] = v.seed(kwargs.get("seed", 0), check_range=False)
    for bad in ("threads", "first_sample", "progress", "keep_samples"):
        if bad in kwargs:
            raise ValueError(f"{bad} is not an argument of pkmsens.distributed.monte_carlo (each task uses one thread)")
    m.monte_carlo(P[0], tol, n=1, **kwargs)  # every argument checked before anything is sent
    m.inverse_kinematics(P)
    split = _can_split_samples()
    with _client(client, address) as c:
        _check(c, [m])
        if split:
            if samples_per_task is None:
                try:
                    workers = max(1, len(c.scheduler_info()["workers"]))
                except Exception:
                    workers = 2
                per = max(1, -(-n * len(P) // (4 * workers)))
                per = min(n, max(per, 10_000))
            else:
                per = v.integer(samples_per_task, "samples_per_task", minimum=1)
            tasks, owner = [], []
            for k, pose in enumerate(P):
                for first in range(0, n, per):
                    tasks.append((m, pose, tol, first, min(per, n - first), kwargs))
                    owner.append(k)
            futures = [c.submit(_task_monte_carlo_part, *t, pure=False) for t in tasks]
            # The parts of each pose are merged on a worker (MonteCarloResult.merge is exact in
            # any order): one result per pose comes back, its histogram only when asked for.
            mine: list[list] = [[] for _ in range(len(P))]
            for f, o in zip(futures, owner):
                mine[o].append(f)
            merged = [c.submit(_task_merge, histogram, *fs, pure=False) for fs in mine]
            results = _gather(c, merged, progress, "Monte Carlo")
        else:
            if samples_per_task is not None:
                log.warning("samples_per_task is ignored: this pkmsens cannot merge partial Monte Carlo runs")
            results = _run(
                c, _task_monte_carlo, [(m, pose, tol, dict(kwargs, n=n)) for pose in P], progress, "Monte Carlo"
            )
            if not histogram:
                results = [r.without_histogram() for r in results]
    return results[0] if single else results


# ---- design sweeps ----------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class SweepResult(Result):
    """A design sweep: a grid of dimensions x the poses.

    names: the swept dimensions; designs (D, len(names)): their values (mm), row by row of the
    grid (the last name varies fastest); poses (N, 3) mm; position (D, N) mm and orientation (D, N)
    rad: the worst cases (kind "worst_case") or P(|dp| <= threshold), P(|dtheta| <= threshold)
    (kind "probability") at every pose, NaN where a design cannot reach the pose; reachable
    (D, N); worst_position / worst_orientation (D,): the worst over the reachable poses (max error,
    or min probability), NaN when a design reaches none; kind as asked."""

    _UNITS = {"designs": "mm", "poses": "mm", "position": "mm or probability", "orientation": "rad or probability"}

    machine: str
    names: tuple
    designs: np.ndarray
    poses: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    reachable: np.ndarray
    worst_position: np.ndarray
    worst_orientation: np.ndarray
    kind: str

    def best(self, measure: str = "position") -> dict:
        """The design whose worst value over the poses is best: the smallest worst-case error, or the
        largest smallest probability; only designs that reach every pose count.

        Parameters
        ----------
        measure : {"position", "orientation"}, optional
            Which worst value.

        Returns
        -------
        dict
            {dimension name: value (mm)}.

        Raises
        ------
        ValueError
            No design reaches every pose.
        """
        v.choice(measure, "measure", ("position", "orientation"))
        worst = getattr(self, f"worst_{measure}").copy()
        worst[~self.reachable.all(axis=1)] = np.nan
        if np.all(np.isnan(worst)):
            raise ValueError("no design of the sweep reaches every pose")
        k = int(np.nanargmax(worst)) if self.kind == "probability" else int(np.nanargmin(worst))
        return dict(zip(self.names, (float(x) for x in self.designs[k])))

    def to_dataframe(self):
        """One row per design: its dimensions and worst values.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels.pandas()
        df = pd.DataFrame(self.designs, columns=list(self.names))
        df[f"worst_position_{'mm' if self.kind == 'worst_case' else 'probability'}"] = self.worst_position
        df[f"worst_orientation_{'rad' if self.kind == 'worst_case' else 'probability'}"] = self.worst_orientation
        df["reaches_all"] = self.reachable.all(axis=1)
        return df


def _task_sweep(name: str, dims: dict, P: np.ndarray, tol: Tolerances, kind: str, position, orientation):
    m = machine(name, **dims)
    out_p = np.full(len(P), np.nan)
    out_o = np.full(len(P), np.nan)
    ok = np.zeros(len(P), bool)
    for i, pose in enumerate(P):
        try:
            m.inverse_kinematics(pose)
        except ValueError:
            continue
        ok[i] = True
    if ok.any():
        Q = P[ok]
        if kind == "worst_case":
            r = m.worst_case(Q, tol)
            out_p[ok], out_o[ok] = r.position, r.orientation
        else:
            pp, po = m.probability(Q, tol, position=position, orientation=orientation)
            out_p[ok], out_o[ok] = pp, po
    return out_p, out_o, ok


def _worst_per_design(a: np.ndarray, kind: str) -> np.ndarray:
    """(D,) the worst value of each row of a (D, N) over its non-NaN entries (the smallest
    probability, or the largest error), NaN for a design that reaches no pose; the all-NaN rows
    are left out rather than silenced (warnings.catch_warnings is not thread-safe)."""
    out = np.full(a.shape[0], np.nan)
    some = ~np.all(np.isnan(a), axis=1)
    if np.any(some):
        out[some] = (np.nanmin if kind == "probability" else np.nanmax)(a[some], axis=1)
    return out


def design_sweep(
    name: str,
    grid: Mapping,
    p: npt.ArrayLike,
    tol: Tolerances,
    *,
    kind: str = "worst_case",
    position: Threshold = MACHINE_DEFAULT,
    orientation: Threshold = MACHINE_DEFAULT,
    fixed: Mapping | None = None,
    client: Any = None,
    address: str | None = None,
    progress: bool = False,
) -> SweepResult:
    """Evaluates every design of a grid of dimensions at poses p on the cluster, one task per design.
    The numbers equal ``pkmsens.machine(name, **design).worst_case(p, tol)`` (or probability).

    Parameters
    ----------
    name : str
        The machine (``pkmsens.machines()``).
    grid : mapping
        {dimension name: values (mm)}: their product is swept (the last name varies fastest).
    p : array_like
        Poses (N, 3), mm.
    tol : Tolerances
        The tolerances.
    kind : {"worst_case", "probability"}, optional
        The exact worst case (max |dp| mm, |dtheta| rad over the tolerance box) or the closed-form
        probability.
    position : float, None or "machine", optional
        Threshold of kind="probability", mm (default the machine's ``default_thresholds``).
    orientation : float, None or "machine", optional
        Threshold, rad.
    fixed : mapping or None, optional
        Other dimensions held fixed (mm).
    client : distributed.Client or None, optional
        A Dask client; with neither client nor address, a LocalCluster is started for the call.
    address : str or None, optional
        The address of a running scheduler ("tcp://host:8786").
    progress : bool, optional
        A tqdm.auto bar of the finished tasks (a widget in Jupyter) when interactive.

    Returns
    -------
    SweepResult

    Raises
    ------
    WorkerError
        A worker without pkmsens, with another version or without the machine (checked before
        anything is sent).
    ValueError
        Bad arguments (checked before anything is sent), or both client and address.
    TypeError
        client is not a Dask client.
    ImportError
        dask or distributed is not installed (``pip install "pkmsens[dask]"``).
    """
    tol = _check_tol(tol)
    v.choice(kind, "kind", ("worst_case", "probability"))
    if not isinstance(grid, Mapping) or not grid:
        raise ValueError("grid must be a non-empty mapping {dimension name: values}")
    fixed = dict(fixed or {})
    names = tuple(grid)
    overlap = set(names) & set(fixed)
    if overlap:
        raise ValueError(f"dimensions both swept and fixed: {', '.join(sorted(overlap))}")
    axes = []
    for k in names:
        a = np.atleast_1d(np.asarray(grid[k], dtype=float))
        if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ValueError(f"grid[{k!r}] must be a non-empty 1-D array of positive finite lengths (mm)")
        axes.append(a)
    from . import machines as _machines

    infos = {i["name"]: i for i in _machines()}
    if name not in infos:
        raise ValueError(f"unknown machine {name!r}; available: {', '.join(infos)}")
    known = [d["name"] for d in infos[name]["dimensions"]]
    unknown = [k for k in (*names, *fixed) if k not in known]
    if unknown:
        raise ValueError(f"unknown dimension {', '.join(map(repr, unknown))} of {name}; allowed: {', '.join(known)}")
    m0 = machine(name, **fixed, **{k: float(a[0]) for k, a in zip(names, axes)})  # values checked here
    position, orientation = _tolerance_analysis._thresholds(
        m0, position, orientation
    )  # "machine": its default_thresholds
    P, _ = _poses(p)
    designs = np.array(list(itertools.product(*axes)), dtype=float)
    if kind == "probability" and tol.distribution != "normal":
        raise ValueError("kind='probability' needs distribution='normal' (the closed form)")
    with _client(client, address) as c:
        _check(c, [name])
        tasks = [
            (name, {**fixed, **dict(zip(names, map(float, d)))}, P, tol, kind, position, orientation) for d in designs
        ]
        parts = _run(c, _task_sweep, tasks, progress, "design sweep")
    pos = np.array([r[0] for r in parts])
    ori = np.array([r[1] for r in parts])
    ok = np.array([r[2] for r in parts])
    wp, wo = _worst_per_design(pos, kind), _worst_per_design(ori, kind)
    return SweepResult(
        machine=name,
        names=names,
        designs=designs,
        poses=P.copy(),
        position=pos,
        orientation=ori,
        reachable=ok,
        worst_position=wp,
        worst_orientation=wo,
        kind=kind,
    )
