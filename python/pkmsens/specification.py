"""Drawing-ready tolerance specifications: rounding to standard values (Renard R10 preferred
numbers, ISO 286 IT grades at the nominal size, or a step), physical names, CSV and JSON files with
units, reading a specification back, and re-checking any specification against a requirement over
the workspace (closed form at every grid pose, exact-model Monte Carlo at the binding poses).
See docs/synthesis.md and docs/tolerances.md."""

from __future__ import annotations

import csv
import io
import json
import math
import numbers
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core, _workspace
from . import _validate as v
from ._error_map import _ball_probability, _error_map, _std_factor, describe_distribution
from ._features import features, physical_label
from ._files import read_text, write_files
from ._joint import joint_probability
from ._labels import ArrayEq as _ArrayEq
from ._labels import is_angle
from ._mc_result import quiet_failed_samples
from ._tolerance import Tolerances, _check_tol, _context

# Renard R10 preferred numbers (ISO 3), one decade.
R10 = (1.00, 1.25, 1.60, 2.00, 2.50, 3.15, 4.00, 5.00, 6.30, 8.00)

# ISO 286-1 standard tolerance grades IT5-IT11 (um) for nominal sizes up to 500 mm: the upper limits
# of the size ranges (mm) and the values per grade.
IT_SIZES = (3, 6, 10, 18, 30, 50, 80, 120, 180, 250, 315, 400, 500)
IT_TABLE = {
    5: (4, 5, 6, 8, 9, 11, 13, 15, 18, 20, 23, 25, 27),
    6: (6, 8, 9, 11, 13, 16, 19, 22, 25, 29, 32, 36, 40),
    7: (10, 12, 15, 18, 21, 25, 30, 35, 40, 46, 52, 57, 63),
    8: (14, 18, 22, 27, 33, 39, 46, 54, 63, 72, 81, 89, 97),
    9: (25, 30, 36, 43, 52, 62, 74, 87, 100, 115, 130, 140, 155),
    10: (40, 48, 58, 70, 84, 100, 120, 140, 160, 185, 210, 230, 250),
    11: (60, 75, 90, 110, 130, 160, 190, 220, 250, 290, 320, 360, 400),
}
IT_FACTORS = {5: 7, 6: 10, 7: 16, 8: 25, 9: 40, 10: 64, 11: 100}  # IT = factor * i

UNITS = {"mm": ("length", 1.0), "um": ("length", 1e-3), "rad": ("angle", 1.0), "mrad": ("angle", 1e-3)}
UNITS["urad"] = ("angle", 1e-6)
UNITS["deg"] = ("angle", math.pi / 180.0)
UNITS["arcmin"] = ("angle", math.pi / 10800.0)
UNITS["arcsec"] = ("angle", math.pi / 648000.0)
_MAX_SPEC_BYTES = 1 << 20


def it_unit(size_mm: float) -> float:
    """The standard tolerance factor i (um) = 0.45 D^(1/3) + 0.001 D, D the geometric mean of the
    limits of the ISO 286 size range holding size_mm (<= 500 mm)."""
    k = _it_range(size_mm)
    lo = 1.0 if k == 0 else IT_SIZES[k - 1]
    D = math.sqrt(lo * IT_SIZES[k])
    return 0.45 * D ** (1.0 / 3.0) + 0.001 * D


def _it_range(size_mm: float) -> int:
    size = v.positive(size_mm, "nominal size (mm)")
    if size > 500:
        raise ValueError(f"ISO 286 IT grades are tabulated here up to 500 mm; nominal size {size:g} mm is beyond")
    return next(k for k, top in enumerate(IT_SIZES) if size <= top)


def it_value(grade: int, size_mm: float) -> float:
    """The ISO 286 standard tolerance ITgrade (mm, the width of the tolerance zone) at size_mm."""
    if grade not in IT_TABLE:
        raise ValueError(f"IT grade must be one of {sorted(IT_TABLE)}, got {grade!r}")
    return IT_TABLE[grade][_it_range(size_mm)] * 1e-3


def round_r10(t: float) -> float:
    """The largest R10 preferred number <= t (rounding down keeps the requirement: smaller tolerances
    never lower the probability of a centred, symmetric unimodal error; Anderson's theorem)."""
    t = float(t)
    e = math.floor(math.log10(t))
    for _ in range(2):
        m = t / 10.0**e
        cands = [r * 10.0**e for r in R10 if r <= m * (1 + 1e-12)]
        if cands:
            return max(cands)
        e -= 1
    return R10[-1] * 10.0**e


def _nominal_sizes(machine) -> dict:
    """Nominal size (mm) per raw length type, from the machine's dimensions (missing: no IT grade)."""
    d = machine.dimensions
    L = d.get("L")
    side = d.get("d")
    out = {"dL1": L, "dL2": L, "db": side, "dc": side}
    r = d.get("r", d.get("r_e"))
    for k in ("dCx", "dCy", "dCz"):
        out[k] = r
    a = d.get("a", d.get("R_a"))
    for k in ("dax", "day", "daz"):
        out[k] = a
    return {k: val for k, val in out.items() if val is not None}


@dataclass(frozen=True, eq=False)
class SpecificationCheck(_ArrayEq):
    """Result of Machine.check_specification.

    poses (N, 3): the grid; p_position, p_orientation, p_joint (N,): closed-form probabilities there
    (normal errors; for other distributions the normal of the same second moments, used only to find
    the binding poses: `closed_form` says which); worst_case_position (mm), worst_case_orientation (rad)
    (N,): the exact worst case over the tolerance box; binding_poses (K, 3): where Monte Carlo ran;
    n: samples per binding pose (n >= 9 P (1 - P) / 0.001^2: a miss of 0.001 in probability is 3
    standard errors); mc_position, mc_orientation, mc_joint, and their se_ (K,): exact-model Monte Carlo;
    holds: the requirement holds at every grid pose (closed form, normal) and within 3 standard errors
    at every binding pose (Monte Carlo); min_probability: the smallest required probability found
    (Monte Carlo); distribution: in words; requirement; note."""

    poses: np.ndarray
    p_position: np.ndarray
    p_orientation: np.ndarray
    p_joint: np.ndarray
    worst_case_position: np.ndarray
    worst_case_orientation: np.ndarray
    closed_form: str
    binding_poses: np.ndarray
    n: int
    mc_position: np.ndarray
    se_position: np.ndarray
    mc_orientation: np.ndarray
    se_orientation: np.ndarray
    mc_joint: np.ndarray
    se_joint: np.ndarray
    holds: bool
    min_probability: float
    distribution: str
    requirement: dict = field(default_factory=dict)
    note: str = ""


def samples_to_resolve(probability: float, miss: float = 1e-3, z: float = 3.0) -> int:
    """n >= z^2 P (1 - P) / miss^2: a miss of `miss` in probability is z standard errors."""
    x = z * z * probability * (1.0 - probability) / (miss * miss)
    return int(math.ceil(x * (1.0 - 1e-12)))  # no extra sample for a rounding error of x


def _requirement(req) -> dict:
    if not isinstance(req, dict):
        raise TypeError(
            "requirement must be a dict {'position': mm, 'orientation': rad, 'probability': P or None, 'joint': bool}"
        )
    allowed = {"position", "orientation", "probability", "joint"}
    unknown = set(req) - allowed
    if unknown:
        raise ValueError(f"requirement: unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")
    eps_p = v.positive(req.get("position"), "requirement['position']", allow_none=True)
    eps_o = v.positive(req.get("orientation"), "requirement['orientation']", allow_none=True)
    if eps_p is None and eps_o is None:
        raise ValueError("requirement: give 'position' (mm) and/or 'orientation' (rad)")
    prob = req.get("probability", 0.99)
    if prob is not None:
        if isinstance(prob, bool) or not isinstance(prob, numbers.Real) or not (0.0 < float(prob) < 1.0):
            raise ValueError(f"requirement['probability'] must be in (0, 1) or None (worst case), got {prob!r}")
        prob = float(prob)
    joint = req.get("joint", False)
    if not isinstance(joint, bool):
        raise TypeError(f"requirement['joint'] must be True or False, got {joint!r}")
    if joint and (eps_p is None or eps_o is None or prob is None):
        raise ValueError("requirement['joint'] needs position, orientation and a probability")
    return {"position": eps_p, "orientation": eps_o, "probability": prob, "joint": joint}


def check_specification(
    machine, spec, requirement, poses=None, grid: int = 11, samples: int | None = None, seed: int = 0, binding: int = 3
) -> SpecificationCheck:
    """Evaluate the full per-parameter specification `spec` (Tolerances, or a mapping {raw label:
    tolerance} in mm and rad, every raw label present) against `requirement` at every pose of the
    grid (or `poses`) in closed form, then by exact-model Monte Carlo (the core's sampler) at the `binding`
    worst poses with `samples` per pose (default samples_to_resolve(P): a miss of 0.001 in probability
    is 3 standard errors; 89100 for P = 0.99)."""
    tol = as_tolerances(spec)
    req = _requirement(requirement)
    eps_p, eps_o, P = req["position"], req["orientation"], req["probability"]
    binding = v.integer(binding, "binding", minimum=1)
    seed = v.integer(seed, "seed", minimum=0)
    if poses is None:
        W = np.asarray(machine.workspace_grid(v.integer(grid, "grid", minimum=2)), float)
    else:
        W, _ = v.poses(poses, "poses")
        _workspace._warn_outside(machine, W, "poses")
    JW = _error_map(machine, np.ascontiguousarray(W), tol.parameters)
    t = np.asarray(tol.values, float)
    dist = tol.distribution
    c = _std_factor(dist, tol.k_sigma)
    var = (c * t) ** 2
    wc = _core.worst_case(machine._core, np.ascontiguousarray(W), t, "uniform", 3.0, tol.parameters)
    wcp, wco = np.asarray(wc["position"]), np.asarray(wc["orientation"])
    N = len(W)
    pp = _ball_probability(JW[:, :3], var, eps_p) if eps_p else np.full(N, np.nan)
    po = _ball_probability(JW[:, 3:], var, eps_o) if eps_o else np.full(N, np.nan)
    pj = np.full(N, np.nan)
    if req["joint"]:
        pj = joint_probability(JW[:, :3], JW[:, 3:], var, eps_p, eps_o, marginals=(pp, po))
    closed = "exact (normal errors)" if dist == "normal" else f"normal surrogate of the same variances ({dist} errors)"
    # the binding poses: the smallest probability (or the largest worst case)
    if P is None:
        score = np.fmax(wcp / eps_p if eps_p else -np.inf, wco / eps_o if eps_o else -np.inf)
        order = np.argsort(-score)
    else:
        score = pj if req["joint"] else np.fmin(pp, po)
        order = np.argsort(score)
    B = W[order[: min(binding, N)]]
    n = samples_to_resolve(P) if (samples is None and P is not None) else (samples or 20000)
    n = v.integer(n, "samples", minimum=100)
    K = len(B)
    mc = {k: np.full(K, np.nan) for k in ("p", "sp", "o", "so", "j", "sj")}
    mx = np.zeros(K)
    sample_dist = dist if P is not None else "uniform"  # worst case: uniform samples fill the box
    for j, q in enumerate(B):
        X = _samples(machine, q, t, sample_dist, tol.k_sigma, n, seed + j, tol.parameters)
        m = max(len(X), 1)
        dpn, dtn = np.linalg.norm(X[:, :3], axis=1), np.linalg.norm(X[:, 3:], axis=1)
        mx[j] = max(dpn.max() / eps_p if eps_p else 0.0, dtn.max() / eps_o if eps_o else 0.0)
        for key, ok in (("p", dpn <= eps_p if eps_p else None), ("o", dtn <= eps_o if eps_o else None)):
            if ok is not None:
                mc[key][j] = ok.mean()
                mc["s" + key][j] = math.sqrt(mc[key][j] * (1 - mc[key][j]) / m)
        if req["joint"]:
            ok = (dpn <= eps_p) & (dtn <= eps_o)
            mc["j"][j] = ok.mean()
            mc["sj"][j] = math.sqrt(mc["j"][j] * (1 - mc["j"][j]) / m)
    if P is None:
        holds = bool(np.all(score <= 1.0 + 1e-9))
        min_p = float("nan")
        note = f"worst case: exact zonotope at {N} poses; {n} uniform exact-model samples at {K} poses (max/eps)"
    else:
        se0 = math.sqrt(P * (1 - P) / n)
        tested = [("j", "sj")] if req["joint"] else [(k, "s" + k) for k, e in (("p", eps_p), ("o", eps_o)) if e]
        ok_mc = all(bool(np.all(mc[k] >= P - 3 * np.maximum(mc[s], se0))) for k, s in tested)
        cf = pj if req["joint"] else np.fmin(np.where(np.isnan(pp), 1.0, pp), np.where(np.isnan(po), 1.0, po))
        ok_cf = bool(np.all(cf >= P - 1e-9)) if dist == "normal" else True
        holds = ok_mc and ok_cf
        min_p = float(min(np.nanmin(mc[k]) for k, _ in tested))
        note = (
            f"closed form ({closed}) at {N} poses; exact-model Monte Carlo at the {K} binding poses with "
            f"n = {n} samples each (>= 9 P (1 - P) / 0.001^2 = {samples_to_resolve(P)}: a miss of 0.001 is "
            "3 standard errors)"
        )
    return SpecificationCheck(
        poses=W,
        p_position=pp,
        p_orientation=po,
        p_joint=pj,
        worst_case_position=wcp,
        worst_case_orientation=wco,
        closed_form=closed,
        binding_poses=B,
        n=n,
        mc_position=mc["p"],
        se_position=mc["sp"],
        mc_orientation=mc["o"],
        se_orientation=mc["so"],
        mc_joint=mc["j"],
        se_joint=mc["sj"],
        holds=holds,
        min_probability=min_p,
        distribution=describe_distribution(dist, tol.k_sigma),
        requirement=req,
        note=note,
    )


def _samples(machine, pose, t, distribution, k_sigma, n, seed, parameters):
    """(n_ok, 6) exact-model errors (dp, dtheta) at pose: the core's threaded sampler (raw parameters;
    the linear model for paper parameters); failed exact solves are left out."""
    tol = Tolerances(values=t, distribution=distribution, k_sigma=k_sigma, parameters=parameters)
    model = "exact" if parameters == "raw" else "linear"
    with _context(quiet_failed_samples, True):
        r = machine.monte_carlo(pose, tol, n=n, seed=seed, threads=0, model=model, keep_samples=True, bins=16)
    X = r.samples
    return X[np.all(np.isfinite(X), axis=1)]


def as_tolerances(spec) -> Tolerances:
    if isinstance(spec, Tolerances):
        return _check_tol(spec)
    if isinstance(spec, Specification):
        return spec.tolerances
    if isinstance(spec, dict):
        labels = list(_core.RAW_PARAMETERS)
        unknown = [k for k in spec if k not in labels]
        if unknown:
            raise ValueError(f"specification: unknown raw labels {unknown[:5]}; allowed: {', '.join(labels[:4])}, ...")
        missing = [k for k in labels if k not in spec]
        if missing:
            raise ValueError(f"specification: every raw error needs a tolerance; missing: {', '.join(missing[:8])}")
        return Tolerances(values=[spec[k] for k in labels])
    raise TypeError("spec must be Tolerances, a Specification or a dict {raw label: tolerance (mm, rad)}")


# ---- the drawing-ready specification ------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Specification(_ArrayEq):
    """A drawing-ready specification (Allocation.specification): rows, one per raw error, with
    label, physical label, name, feature, datum, unit, the allocated and the specified (rounded)
    tolerance, the rounding used, and status ("binds", "within bounds" or "free (>= bound)");
    tolerances: the rounded Tolerances (mm, rad, the allocation's distribution); check: the
    SpecificationCheck of the rounded set (None when not re-verified); machine: its name."""

    rows: list
    tolerances: Tolerances
    rounding: str
    requirement: dict
    distribution: str
    check: SpecificationCheck | None
    machine: str

    def to_csv(self) -> str:
        """CSV text with a header; angles in deg, lengths in mm (the unit column says which).

        Returns
        -------
        str
            The CSV text (label, physical, name, feature, datum, tolerance, unit, allocated, status).
        """
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["label", "physical", "name", "feature", "datum", "tolerance", "unit", "allocated", "status"])
        for r in self.rows:
            w.writerow(
                [
                    r["label"],
                    r["physical"],
                    r["name"],
                    r["feature"],
                    r["datum"],
                    _fmt(r["display"]),
                    r["display_unit"],
                    _fmt(r["allocated_display"]),
                    r["status"],
                ]
            )
        return buf.getvalue()

    def to_json(self) -> str:
        """The specification as strict JSON, with its units, rounding, distribution, requirement and re-check.

        Returns
        -------
        str
            The JSON text.
        """
        doc = {
            "machine": self.machine,
            "units": {"length": "mm", "angle": "deg", "library": "mm and rad"},
            "rounding": self.rounding,
            "distribution": self.distribution,
            "requirement": self.requirement,
            "check": None
            if self.check is None
            else {"holds": self.check.holds, "n": self.check.n, "min_probability": self.check.min_probability},
            "tolerances": [
                {k: r[k] for k in ("label", "physical", "name", "feature", "datum", "status")}
                | {"tolerance": r["display"], "unit": r["display_unit"], "value_mm_or_rad": r["value"]}
                for r in self.rows
            ],
        }
        return json.dumps(doc, indent=2, allow_nan=False)

    def write(self, out: str | os.PathLike, *, force: bool = False) -> Any:
        """specification.csv and specification.json into the folder `out` (pkmsens._files.write_files).

        Parameters
        ----------
        out : str or os.PathLike
            The folder (created; the package's output policy applies).
        force : bool, optional
            Move files that pkmsens did not write aside instead of refusing.

        Returns
        -------
        WriteResult
            The folder, the files written, what was moved aside.
        """
        return write_files(
            out,
            {"specification.csv": self.to_csv(), "specification.json": self.to_json()},
            command="specification",
            force=force,
        )


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def make_specification(machine, a, rounding="R10", verify: bool = True, samples: int | None = None, seed: int = 0):
    """The Specification of the allocation `a` of `machine` (see Allocation.specification)."""
    labels = list(a.tolerances.labels)
    if a.tolerances.parameters != "raw":
        raise ValueError("a drawing-ready specification needs raw parameters (parameters='raw')")
    t = np.asarray(a.tolerances.values, float)
    lo, hi = (np.asarray(b, float) for b in a.bounds) if a.bounds else (np.zeros_like(t), np.full_like(t, np.inf))
    sizes = _nominal_sizes(machine)
    step = None
    if isinstance(rounding, str):
        v.choice(rounding, "rounding", ("R10", "IT", "none"))
        how = rounding
    else:
        step = v.positive(rounding, "rounding (a step in mm for lengths)")
        how = f"step {step:g} mm (angles R10)"
    rows = []
    new = np.empty_like(t)
    feats = features(machine.name, labels)
    for k, (lab, f) in enumerate(zip(labels, feats)):
        angle = is_angle(lab)
        x = t[k]
        free = hi[k] < np.inf and x >= hi[k] * (1 - 1e-6)
        if rounding == "none":
            r, used = x, "none"
        elif angle or rounding == "R10" or (rounding == "IT" and lab[:-1] not in sizes):
            r, used = round_r10(x), "R10"
        elif rounding == "IT":
            size = sizes[lab[:-1]]
            grades = [g for g in sorted(IT_TABLE, reverse=True) if it_value(g, size) / 2 <= x * (1 + 1e-12)]
            if grades:
                g = grades[0]
                r, used = it_value(g, size) / 2, f"IT{g} at {size:g} mm (+- IT/2)"
            else:
                r, used = round_r10(x), "R10 (finer than IT5)"
        else:
            r = math.floor(x / step * (1 + 1e-12)) * step
            if r <= 0:
                r = round_r10(x)
                used = "R10 (below one step)"
            else:
                used = f"step {step:g} mm"
        new[k] = r
        status = "free (>= bound)" if free else "at lower bound" if x <= lo[k] * (1 + 1e-6) else "specified"
        rows.append(
            dict(
                f,
                value=float(r),
                allocated=float(x),
                display=math.degrees(r) if angle else float(r),
                allocated_display=math.degrees(x) if angle else float(x),
                display_unit="deg" if angle else "mm",
                rounding=used,
                status=status,
            )
        )
    tol = Tolerances(values=new, distribution=a.tolerances.distribution, k_sigma=a.tolerances.k_sigma)
    req = {k: a.requirement.get(k) for k in ("position", "orientation", "probability", "joint")}
    req["joint"] = bool(req["joint"])
    check = None
    if verify:
        check = check_specification(machine, tol, req, poses=None, grid=7, samples=samples, seed=seed)
    return Specification(
        rows=rows,
        tolerances=tol,
        rounding=how,
        requirement=req,
        distribution=describe_distribution(
            a.tolerances.distribution, a.tolerances.k_sigma, a.requirement.get("shift", 0.0) or 0.0
        ),
        check=check,
        machine=machine.name,
    )


def read_specification(path, machine=None) -> Tolerances:
    """A specification CSV (the columns `label` (raw or physical label), `tolerance` and `unit`; other
    columns ignored; pkmsens._files.read_text: bounded, UTF-8) as Tolerances (mm, rad)."""
    text = read_text(path, limit=_MAX_SPEC_BYTES, what="specification file")
    try:
        rows = list(csv.reader(io.StringIO(text, newline=""), strict=True))
    except csv.Error as exc:
        raise ValueError(
            f"specification file {path}: not valid CSV ({exc}); expected comma-separated rows with a header "
            "label, tolerance, unit and a quoted cell for any text with commas, quotes or line breaks"
        ) from None
    if not rows:
        raise ValueError(f"specification file {path}: empty (expected a header with label, tolerance, unit)")
    head = [h.strip().lower() for h in rows[0]]
    for col in ("label", "tolerance", "unit"):
        if col not in head:
            raise ValueError(f"specification file {path}: no column {col!r} in the header {rows[0]!r}")
    il, it, iu = head.index("label"), head.index("tolerance"), head.index("unit")
    labels = list(_core.RAW_PARAMETERS)
    name = getattr(machine, "name", "")
    phys = {physical_label(name, lab): lab for lab in labels} if name else {}
    vals = {}
    for n, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) <= max(il, it, iu):
            raise ValueError(f"specification file {path}, line {n}: {len(row)} fields, expected {len(head)}")
        lab, val, unit = row[il].strip(), row[it].strip(), row[iu].strip()
        if lab not in labels:
            lab = phys.get(lab, lab)  # a physical label (dLp1 ...) of this machine
        if lab not in labels:
            raise ValueError(f"specification file {path}, line {n}: unknown label {row[il]!r}; allowed: a raw label")
        if unit not in UNITS:
            raise ValueError(f"specification file {path}, line {n}: unit {unit!r}; allowed: {', '.join(UNITS)}")
        kind, factor = UNITS[unit]
        if (kind == "angle") != is_angle(lab):
            raise ValueError(
                f"specification file {path}, line {n}: {lab} is {'an angle' if is_angle(lab) else 'a length'}, "
                f"but the unit is {unit}"
            )
        try:
            x = float(val)
        except ValueError:
            raise ValueError(f"specification file {path}, line {n}: tolerance {val!r} is not a number") from None
        if not (math.isfinite(x) and x >= 0):
            raise ValueError(f"specification file {path}, line {n}: tolerance must be finite and >= 0, got {val!r}")
        if lab in vals:
            raise ValueError(f"specification file {path}, line {n}: {lab} is given twice")
        vals[lab] = x * factor
    missing = [lab for lab in labels if lab not in vals]
    if missing:
        raise ValueError(f"specification file {path}: missing tolerances for {', '.join(missing[:8])}")
    return Tolerances(values=[vals[lab] for lab in labels])
