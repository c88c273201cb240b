"""The computations behind the report: every number it shows comes from here, through the
public pkmsens API only (Orthoglide, Tolerances and their methods).

Each function returns plain dicts of numpy arrays; nothing here draws or writes files.
Conventions (SPEC 2, 4, 5): lengths mm, angles rad (degrees only when a key says _deg).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import pkmsens

from . import paper

DEG = np.pi / 180.0
POSES = ("Q1", "O", "Q2")
LEG1 = ("a1", "h1", "k1", "rho1", "L1", "r1")
MU_NAMES = tuple(s[:-1] for s in pkmsens.POSITION_PARAMETERS[:11])       # dL dex ... dgy
NU_NAMES = tuple(s[:-1] for s in pkmsens.ORIENTATION_PARAMETERS[:6])     # dl dm dthAx dthAy dgx dgy
MU_DIMENSIONAL = ("dL", "dex", "dey", "dez", "dl", "dm")
MU_ANGULAR = ("dthAx", "dthAy", "dthAz", "dgx", "dgy")
NU_DIMENSIONAL = ("dl", "dm")
NU_ANGULAR = ("dthAx", "dthAy", "dgx", "dgy")


@dataclass
class Settings:
    """Grid sizes and sample counts of one run (full or --quick)."""

    quick: bool = False
    seed: int = 0
    threads: int = 0
    progress: bool = True
    grid_n: int = 21            # points per axis of the C_u grid for "mean over C_u" (SPEC 2)
    diag_n: int = 101           # points along Q1Q2
    mc_n: int = 1_000_000       # Monte Carlo samples per pose (Table 1, pdfs)
    mc_bins: int = 200
    pdf_points: int = 121       # thresholds at which the closed-form CDF is differentiated
    # a (guide origin, the pivot of the guide angle errors dthA): 414.79 is the start of the stroke over C_u,
    # 341.58 puts rho_i = 0 at O, 162.6 puts rho_i = 0 at Q2 (see named_a); the paper gives none.
    a_values: np.ndarray = field(default_factory=lambda: np.arange(160.0, 650.1, 10.0))
    k_sigmas: tuple = (1.0, 2.0, 3.0)
    k_fine: np.ndarray = field(default_factory=lambda: np.round(np.arange(0.8, 3.001, 0.1), 2))
    cube_n: int = 21            # worst case / closed form over the cube: points per axis
    slice_n: int = 41           # points per axis of the map slices z = lo, 0, hi
    lin_slice_n: int = 11       # linearisation map: points per axis of each slice
    lin_samples: int = 4000     # samples per pose of the linearisation map
    lin_scales: tuple = (1.0, 3.0, 10.0, 30.0, 100.0)

    @classmethod
    def make(cls, quick: bool, seed: int = 0, threads: int = 0, progress: bool = True) -> "Settings":
        if not quick:
            return cls(quick=False, seed=seed, threads=threads, progress=progress)
        return cls(quick=True, seed=seed, threads=threads, progress=progress, grid_n=7, diag_n=21,
                   mc_n=20_000, mc_bins=60, pdf_points=31, a_values=np.array([160.0, 341.58, 414.79, 500.0, 650.0]),
                   k_fine=np.array([1.0, 1.5, 2.0, 3.0]),
                   cube_n=5, slice_n=7, lin_slice_n=3, lin_samples=200, lin_scales=(1.0, 10.0))


def tolerances(parameters="raw", k_sigma=3.0, scale=1.0) -> "pkmsens.Tolerances":
    """The paper's tolerances (0.05 mm, 0.03 deg) on a parameter set, normal with sigma = t/k."""
    return pkmsens.Tolerances(length=scale * paper.TOL_LENGTH_MM, angle=scale * paper.TOL_ANGLE_DEG * DEG,
                              distribution="normal", k_sigma=k_sigma, parameters=parameters)


def threshold_position() -> float:
    return paper.THRESHOLD_POSITION_MM


def threshold_orientation() -> float:
    return paper.THRESHOLD_ORIENTATION_DEG * DEG


def has_tolerance_api() -> bool:
    return all(hasattr(pkmsens.Orthoglide, k) for k in ("worst_case", "probability", "monte_carlo"))


def diagonal(m, n):
    """n poses along Q1Q2: s = p_x = p_y = p_z, and the poses (n, 3)."""
    s = np.linspace(m.Q1[0], m.Q2[0], n)
    if not np.any(np.isclose(s, 0.0)):
        s = np.sort(np.append(s, 0.0))           # always include O
    return s, np.repeat(s[:, None], 3, axis=1)


def cube_grid(m, n):
    lo, hi = m.workspace
    axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    return axes, np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def slices(m, n):
    """Three slices z = lo, 0, hi of the cube: (z levels, x axis, y axis, poses (3, n*n, 3))."""
    lo, hi = m.workspace
    zs = (lo[2], 0.0, hi[2])
    x = np.union1d(np.linspace(lo[0], hi[0], n), [0.0])      # O lies on the middle slice
    y = np.union1d(np.linspace(lo[1], hi[1], n), [0.0])
    X, Y = np.meshgrid(x, y, indexing="ij")
    poses = np.stack([np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)]) for z in zs])
    return zs, x, y, poses


def argext(values, poses):
    """(min, its pose, max, its pose) of values over poses."""
    i, j = int(np.argmin(values)), int(np.argmax(values))
    return float(values[i]), poses[i].copy(), float(values[j]), poses[j].copy()


# ---- machine geometry (figures 1-3) -------------------------------------------------------------
def geometry(m, p):
    """Points of the nominal machine at pose p (SPEC 1): A_i, B_i, B_ij, C_i, C_ij, guide ends."""
    R = m.leg_frames
    a, r, d = m.a, m.r, m.d
    rho = m.inverse_kinematics(p)
    e1, e2 = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    out = {"P": np.asarray(p, float), "A": [], "B": [], "Bj": [], "C": [], "Cj": [], "u": [], "w": [], "rho": rho,
           "stroke": stroke(m)[1]}
    for i in range(3):
        A = R[i] @ np.array([-a, 0, 0])
        u, z = R[i] @ e1, R[i] @ e2
        B = A + rho[i] * u
        C = p + R[i] @ np.array([-r, 0, 0])
        out["u"].append(u)
        out["w"].append((C - B) / m.L)
        out["A"].append(A)
        out["B"].append(B)
        out["C"].append(C)
        out["Bj"].append((B + d / 2 * z, B - d / 2 * z))
        out["Cj"].append((C + d / 2 * z, C - d / 2 * z))
    return out


def named_a(m):
    """Values of a with a meaning: the start of the stroke over C_u (our default), rho_i = 0 at O (joint
    coordinates measured from the isotropic pose), rho_i = 0 at Q2 (guide pivot at the slider at Q2)."""
    r_o = float(m.inverse_kinematics(m.O)[0])
    r_q2 = float(m.inverse_kinematics(m.Q2)[0])
    return {"start of stroke (default)": float(m.a), "rho_i = 0 at O": float(m.a) - r_o,
            "rho_i = 0 at Q2": float(m.a) - r_q2}


def stroke(m):
    """rho range over the cube (corners suffice: rho_i is monotonic in p along its own axis)."""
    axes, G = cube_grid(m, 5)
    rho = m.inverse_kinematics(G)
    return float(rho.min()), float(rho.max())


# ---- linkage method (figures 4-15) ---------------------------------------------------------------
def linkage(m, S: Settings):
    axes, G = cube_grid(m, S.grid_n)
    C = m.linkage_sensitivity(G)                      # (N, 3, 18)
    s, D = diagonal(m, S.diag_n)
    Cd = m.linkage_sensitivity(D)
    out = {
        "grid_n": S.grid_n, "grid": G,
        "mean_abs": np.abs(C).mean(axis=0),           # (3, 18): mean |C_mk|
        "mean_norm": np.linalg.norm(C, axis=1).mean(axis=0),   # (18,): mean |C_:k|
        "global_grid": {"p": np.linalg.norm(C, axis=(1, 2)),   # |C|_F
                        "px": np.linalg.norm(C[:, 0], axis=1), "py": np.linalg.norm(C[:, 1], axis=1),
                        "pz": np.linalg.norm(C[:, 2], axis=1)},
        "s": s, "diag": D, "C_diag": Cd,
        "at": {k: m.linkage_sensitivity(m.points[k]) for k in POSES},
    }
    out["global_diag"] = {"p": np.linalg.norm(Cd, axis=(1, 2)), "px": np.linalg.norm(Cd[:, 0], axis=1),
                          "py": np.linalg.norm(Cd[:, 1], axis=1), "pz": np.linalg.norm(Cd[:, 2], axis=1)}
    return out


# ---- differential vector method (figures 21-22) ------------------------------------------------
def dvm(m, S: Settings):
    s, D = diagonal(m, S.diag_n)
    return {"s": s, "diag": D, "mu": m.mu(D), "nu": m.nu(D), "nu_small": m.nu_small_angle(D),
            "vtf": m.velocity_transmission_factors(D),
            "at": {k: {"mu": m.mu(m.points[k]), "nu": m.nu(m.points[k]), "dvm": m.dvm(m.points[k])}
                   for k in POSES}}


def vtf_over_cube(m, S: Settings):
    axes, G = cube_grid(m, S.grid_n)
    v = m.velocity_transmission_factors(G)
    return {"min": float(v.min()), "max": float(v.max()),
            "at": {k: m.velocity_transmission_factors(m.points[k]) for k in POSES}}


# ---- tolerance analysis (figures 23-26, Table 1) -------------------------------------------------
def worst_case_diagonal(m, S: Settings):
    s, D = diagonal(m, S.diag_n)
    out = {"s": s}
    for ps in ("raw", "paper"):
        w = m.worst_case(D, tolerances(ps))
        out[ps] = {"position": np.asarray(w.position), "orientation": np.asarray(w.orientation),
                   "position_bounds": np.asarray(w.position_bounds),
                   "orientation_bounds": np.asarray(w.orientation_bounds)}
    return out


def closed_form_cdf(m, p, tol, grid_pos, grid_ori):
    """P(|dp| <= t) on grid_pos (mm) and P(|dtheta| <= t) on grid_ori (rad), closed form."""
    Fp = np.array([m.probability(p, tol, position=float(t), orientation=0.0)[0] for t in grid_pos])
    Fo = np.array([m.probability(p, tol, position=0.0, orientation=float(t))[1] for t in grid_ori])
    return Fp, Fo


def pdf_from_cdf(grid, F):
    """Central differences of a CDF sampled on grid -> pdf at the grid points."""
    return np.gradient(F, grid)


def table1(m, S: Settings, tol, label):
    """Monte Carlo (n = S.mc_n per pose, with standard errors) and the closed form at Q1, O, Q2,
    plus the histograms and the closed-form pdfs of figures 24-26."""
    tp, to = threshold_position(), threshold_orientation()
    out = {"label": label, "tol": tol, "poses": {}}
    for k in POSES:
        p = m.points[k]
        t0 = time.perf_counter()
        r = m.monte_carlo(p, tol, n=S.mc_n, seed=S.seed, threads=S.threads, model="linear",
                          position=tp, orientation=to, bins=S.mc_bins)
        t_mc = time.perf_counter() - t0
        cp, co = m.probability(p, tol, position=tp, orientation=to)
        ep, dp_ = r.histogram_position
        eo, do_ = r.histogram_orientation
        qp, qo = r.quantile(0.9999)
        gp = np.linspace(0.0, 1.15 * qp, S.pdf_points)
        go = np.linspace(0.0, 1.15 * qo, S.pdf_points)
        Fp, Fo = closed_form_cdf(m, p, tol, gp, go)
        out["poses"][k] = {
            "mc_p_position": r.p_position, "mc_se_position": r.se_position,
            "mc_p_orientation": r.p_orientation, "mc_se_orientation": r.se_orientation,
            "cf_p_position": cp, "cf_p_orientation": co,
            "mean": r.mean, "std": r.std, "q99": r.quantile(0.99), "n": r.n, "n_failed": r.n_failed,
            "hist_position": (ep, dp_), "hist_orientation": (eo, do_),
            "cdf_position": (gp, Fp), "cdf_orientation": (go, Fo),
            "pdf_position": (gp, pdf_from_cdf(gp, Fp)), "pdf_orientation": (go, pdf_from_cdf(go, Fo)),
            "time_mc": t_mc,
        }
    return out


# ---- how items 7-9 move with the unstated conventions --------------------------------------------
def item7_over_a(S: Settings):
    """Position error at Q2 for dthAy = 1 deg, as a function of a (guide origin)."""
    rows = []
    col = pkmsens.RAW_PARAMETERS.index
    for a in S.a_values:
        m = pkmsens.Orthoglide(a=float(a))
        q2 = m.Q2
        mu = m.mu(q2)[MU_NAMES.index("dthAy")]
        J = m.dvm(q2).J
        one_leg_linear = float(np.linalg.norm(J[:, pkmsens.POSITION_PARAMETERS.index("dthAy1")])) * DEG
        e = np.zeros(60)
        e[col("dthAy1")] = DEG
        dp1, _ = m.pose_error(q2, e)
        e3 = np.zeros(60)
        for i in (1, 2, 3):
            e3[col(f"dthAy{i}")] = DEG
        dp3, _ = m.pose_error(q2, e3)
        # statement 6 against a: are dthAy, dthAz the two largest angular mu along the diagonal?
        s, D = diagonal(m, S.diag_n)
        mu_d = m.mu(D)[:, [MU_NAMES.index(n) for n in MU_ANGULAR]]
        nz = np.abs(s) > 1e-9
        top2 = np.sort(np.argsort(-mu_d, axis=1)[:, :2], axis=1)
        want = sorted([MU_ANGULAR.index("dthAy"), MU_ANGULAR.index("dthAz")])
        frac = float(np.mean(np.all(top2[nz] == want, axis=1)))
        mq1 = m.mu(m.Q1)
        rows.append((float(a), mu * DEG, one_leg_linear, float(np.linalg.norm(dp1)), float(np.linalg.norm(dp3)),
                     float(m.inverse_kinematics(q2)[0]), frac, mq1[MU_NAMES.index("dthAz")],
                     mq1[MU_NAMES.index("dgy")], float(m.inverse_kinematics(m.Q1)[0])))
    arr = np.array(rows)
    return {"a": arr[:, 0], "mu_1deg": arr[:, 1], "one_leg_linear": arr[:, 2], "one_leg_exact": arr[:, 3],
            "three_legs_exact": arr[:, 4], "rho_q2": arr[:, 5], "frac_top2": arr[:, 6],
            "mu_dthAz_q1": arr[:, 7], "mu_dgy_q1": arr[:, 8], "rho_q1": arr[:, 9]}


def crossing(x, y, target):
    """x values where the piecewise-linear y(x) crosses target (may be empty)."""
    out = []
    for i in range(len(x) - 1):
        y0, y1 = y[i] - target, y[i + 1] - target
        if y0 == 0:
            out.append(float(x[i]))
        elif y0 * y1 < 0:
            out.append(float(x[i] + (x[i + 1] - x[i]) * y0 / (y0 - y1)))
    if len(y) and y[-1] == target:
        out.append(float(x[-1]))
    return out


def item8_over_a(S: Settings):
    """Worst case at Q2 (exact and the two cheap bounds) vs a, for both parameter sets."""
    out = {"a": np.asarray(S.a_values, float)}
    for ps in ("raw", "paper"):
        pos, ori, pb, ob = [], [], [], []
        for a in S.a_values:
            m = pkmsens.Orthoglide(a=float(a))
            w = m.worst_case(m.Q2, tolerances(ps))
            pos.append(w.position)
            ori.append(w.orientation)
            pb.append(np.asarray(w.position_bounds))
            ob.append(np.asarray(w.orientation_bounds))
        out[ps] = {"position": np.array(pos), "orientation": np.array(ori),
                   "position_bounds": np.array(pb), "orientation_bounds": np.array(ob)}
    return out


def item9_grid(S: Settings, a_values, k_values):
    """Closed-form Table 1 on a grid of conventions: set x k_sigma x a -> (6,) probabilities."""
    tp, to = threshold_position(), threshold_orientation()
    out = {"a": np.asarray(a_values, float), "k": np.asarray(k_values, float), "sets": ("raw", "paper")}
    P = np.zeros((2, len(k_values), len(a_values), 6))
    for ia, a in enumerate(a_values):
        m = pkmsens.Orthoglide(a=float(a))
        P3 = np.stack([m.points[k] for k in POSES])
        for js, ps in enumerate(out["sets"]):
            for jk, k in enumerate(k_values):
                pp, po = m.probability(P3, tolerances(ps, k_sigma=float(k)), position=tp, orientation=to)
                P[js, jk, ia, :3] = pp
                P[js, jk, ia, 3:] = po
    out["P"] = P
    ref = np.array(paper.TABLE1_POSITION + paper.TABLE1_ORIENTATION)
    out["paper"] = ref
    diff = P - ref
    out["rms"] = np.sqrt(np.mean(diff ** 2, axis=-1))
    out["rms_position"] = np.sqrt(np.mean(diff[..., :3] ** 2, axis=-1))
    out["rms_orientation"] = np.sqrt(np.mean(diff[..., 3:] ** 2, axis=-1))
    se = np.sqrt(ref * (1 - ref) / paper.TABLE1_SAMPLES)    # binomial SE of the paper's own sampling
    out["chi2"] = np.sum((diff / se) ** 2, axis=-1)
    out["within_2se"] = np.sum(np.all(np.abs(diff / se) <= 2, axis=-1))     # conventions matching all six
    out["best"] = _best(out, "rms")
    out["best_position"] = _best(out, "rms_position")
    out["best_orientation"] = _best(out, "rms_orientation")
    return out


def _best(G, key):
    js, jk, ia = np.unravel_index(np.argmin(G[key]), G[key].shape)
    return {"set": G["sets"][js], "k_sigma": float(G["k"][jk]), "a": float(G["a"][ia]),
            "rms": float(G["rms"][js, jk, ia]), key: float(G[key][js, jk, ia]), "P": G["P"][js, jk, ia].copy(),
            "chi2": float(G["chi2"][js, jk, ia]),
            "at_range_edge": bool(ia in (0, len(G["a"]) - 1) and G["a"].size > 1)}


# ---- beyond the paper ---------------------------------------------------------------------------
def linearisation_map(m, S: Settings, bar=None):
    """Exact against linear model, same raw draws (same seed, 60-parameter path), per pose of three
    slices z = lo, 0, hi: relative RMS of the per-sample difference and relative change of the
    0.99 quantile, for position and orientation."""
    tol = tolerances("raw")
    zs, x, y, poses = slices(m, S.lin_slice_n)
    keys = ("rel_rms_position", "rel_rms_orientation", "rel_q99_position", "rel_q99_orientation")
    res = {k: np.zeros(poses.shape[:2]) for k in keys}
    n_failed = 0
    for iz in range(3):
        for j, p in enumerate(poses[iz]):
            d = _lin_vs_exact(m, p, tol, S)
            for k in keys:
                res[k][iz, j] = d[k]
            n_failed += d["n_failed"]
            if bar is not None:
                bar.update(1)
    out = {"z": zs, "x": x, "y": y, "poses": poses, "n_failed": n_failed, "samples": S.lin_samples}
    out.update({k: v.reshape(3, len(x), len(y)) for k, v in res.items()})
    return out


def _lin_vs_exact(m, p, tol, S: Settings):
    kw = dict(n=S.lin_samples, seed=S.seed, threads=S.threads, keep_samples=True, position=None,
              orientation=None, bins=20)
    lin = m.monte_carlo(p, tol, model="linear", gaussian_shortcut=False, **kw)
    ex = m.monte_carlo(p, tol, model="exact", **kw)
    a, b = np.asarray(lin.samples), np.asarray(ex.samples)
    ok = np.ones(len(a), bool)
    if ex.n_failed:
        ok[np.asarray(ex.failed_indices, int)] = False
    a, b = a[ok], b[ok]
    npl, nol = np.linalg.norm(a[:, :3], axis=1), np.linalg.norm(a[:, 3:], axis=1)
    npe, noe = np.linalg.norm(b[:, :3], axis=1), np.linalg.norm(b[:, 3:], axis=1)
    rms = lambda v: float(np.sqrt(np.mean(v ** 2)))
    return {
        "rel_rms_position": rms(np.linalg.norm(b[:, :3] - a[:, :3], axis=1)) / rms(npl),
        "rel_rms_orientation": rms(np.linalg.norm(b[:, 3:] - a[:, 3:], axis=1)) / rms(nol),
        "rel_q99_position": float(np.quantile(npe, 0.99) / np.quantile(npl, 0.99) - 1),
        "rel_q99_orientation": float(np.quantile(noe, 0.99) / np.quantile(nol, 0.99) - 1),
        "n_failed": int(ex.n_failed),
    }


def linearisation_scaling(m, S: Settings):
    """Relative linearisation error at Q1, O, Q2 when all tolerances are scaled by a factor."""
    out = {"scales": np.asarray(S.lin_scales, float)}
    for k in POSES:
        rows = [_lin_vs_exact(m, m.points[k], tolerances("raw", scale=f), S) for f in S.lin_scales]
        out[k] = {key: np.array([r[key] for r in rows]) for key in rows[0]}
    return out


def cube_maps(m, m_closest, S: Settings, tol_closest):
    """Worst case (raw parameters) and closed-form probabilities over the whole cube: a 3-D grid for
    the extremes and three slices z = lo, 0, hi for the maps. Closed form for the default
    convention (machine m) and for the convention closest to the paper's Table 1 (m_closest: its a)."""
    tp, to = threshold_position(), threshold_orientation()
    axes, G = cube_grid(m, S.cube_n)
    zs, x, y, SP = slices(m, S.slice_n)
    flat = SP.reshape(-1, 3)
    named = np.stack([m.points[k] for k in POSES])
    allp = np.vstack([G, named, flat])
    n0 = len(G) + len(named)
    tol = tolerances("raw")
    w = m.worst_case(allp, tol)
    pd, od = m.probability(allp, tol, position=tp, orientation=to)
    pc, oc = m_closest.probability(allp, tol_closest, position=tp, orientation=to)
    fields = {"wc_position": np.asarray(w.position), "wc_orientation_deg": np.asarray(w.orientation) / DEG,
              "p_position_default": np.asarray(pd), "p_orientation_default": np.asarray(od),
              "p_position_closest": np.asarray(pc), "p_orientation_closest": np.asarray(oc)}
    out = {"z": zs, "x": x, "y": y, "cube_n": S.cube_n, "slice_n": len(x), "extremes": {}, "maps": {}}
    for k, v in fields.items():
        out["maps"][k] = v[n0:].reshape(3, len(x), len(y))
        out["extremes"][k] = argext(v, allp)
    return out
