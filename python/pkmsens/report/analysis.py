"""The computations behind the report: every number it shows comes from here, through the
public pkmsens API only (Orthoglide, Tolerances and their methods).

Each function returns plain dicts of numpy arrays; nothing here draws or writes files.
Conventions (docs/math.md#linkage-method, #tolerance-analysis, #paper-reproduction): lengths mm, angles rad
(degrees only when a key says _deg).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import pkmsens

from .._labels import is_angle
from . import paper

DEG = np.pi / 180.0
POSES = ("Q1", "O", "Q2")
LEG1 = ("a1", "h1", "k1", "rho1", "L1", "r1")
MU_NAMES = tuple(s[:-1] for s in pkmsens.POSITION_PARAMETERS[:11])  # dL dex ... dgy
NU_NAMES = tuple(s[:-1] for s in pkmsens.ORIENTATION_PARAMETERS[:6])  # dl dm dthAx dthAy dgx dgy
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
    grid_n: int = 21  # points per axis of the C_u grid for "mean over C_u" (docs/math.md#linkage-method)
    diag_n: int = 101  # points along Q1Q2
    mc_n: int = 1_000_000  # Monte Carlo samples per pose (Table 1, pdfs)
    mc_bins: int = 200
    pdf_points: int = 121  # thresholds at which the closed-form CDF is differentiated
    # a (guide origin, the pivot of the guide angle errors dthA): 414.79 is the start of the stroke over C_u,
    # 341.58 puts rho_i = 0 at O, 162.6 puts rho_i = 0 at Q2 (see named_a); the paper gives none.
    a_values: np.ndarray = field(default_factory=lambda: np.arange(160.0, 650.1, 10.0))
    k_sigmas: tuple = (1.0, 2.0, 3.0)
    k_fine: np.ndarray = field(default_factory=lambda: np.round(np.arange(0.8, 3.001, 0.1), 2))
    cube_n: int = 21  # worst case / closed form over the cube: points per axis
    slice_n: int = 41  # points per axis of the map slices z = lo, 0, hi
    lin_slice_n: int = 11  # linearisation map: points per axis of each slice
    lin_samples: int = 4000  # samples per pose of the linearisation map
    lin_scales: tuple = (1.0, 3.0, 10.0, 30.0, 100.0)
    k_wide: tuple = (0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.5, 2.0, 2.5, 3.0)  # widened exploration (all families)
    uniform_n: int = 20_000  # Monte Carlo samples per pose for uniform errors
    coef_n: int = 11  # statement 12: points per axis of the grid of the sampled search over C_u
    dim_factors: np.ndarray = field(default_factory=lambda: np.round(np.linspace(0.8, 1.3, 26), 3))
    sobol_n: tuple = (1000, 60_000)  # exact and linear paired samples of the Sobol indices
    calib_machines: int = 200  # simulated machines of the calibration Monte Carlo

    @classmethod
    def make(cls, quick: bool, seed: int = 0, threads: int = 0, progress: bool = True) -> Settings:
        if not quick:
            return cls(quick=False, seed=seed, threads=threads, progress=progress)
        return cls(
            quick=True,
            seed=seed,
            threads=threads,
            progress=progress,
            grid_n=7,
            diag_n=21,
            mc_n=20_000,
            mc_bins=60,
            pdf_points=31,
            a_values=np.array([160.0, 341.58, 414.79, 500.0, 650.0]),
            k_fine=np.array([1.0, 1.5, 2.0, 3.0]),
            cube_n=5,
            slice_n=7,
            lin_slice_n=3,
            lin_samples=200,
            lin_scales=(1.0, 10.0),
            k_wide=(0.5, 1.0, 2.0, 3.0),
            uniform_n=5000,
            coef_n=5,
            dim_factors=np.array([0.8, 0.9, 1.0, 1.1, 1.2, 1.3]),
            sobol_n=(300, 10_000),
            calib_machines=20,
        )


def tolerances(parameters="raw", k_sigma=3.0, scale=1.0) -> pkmsens.Tolerances:
    """The paper's tolerances (0.05 mm, 0.03 deg) on a parameter set, normal with sigma = t/k."""
    return pkmsens.Tolerances(
        length=scale * paper.TOL_LENGTH_MM,
        angle=scale * paper.TOL_ANGLE_DEG * DEG,
        distribution="normal",
        k_sigma=k_sigma,
        parameters=parameters,
    )


def threshold_position() -> float:
    return paper.THRESHOLD_POSITION_MM


def threshold_orientation() -> float:
    return paper.THRESHOLD_ORIENTATION_DEG * DEG


def diagonal(m, n):
    """n poses along Q1Q2: s = p_x = p_y = p_z, and the poses (n, 3)."""
    s = np.linspace(m.Q1[0], m.Q2[0], n)
    if not np.any(np.isclose(s, 0.0)):
        s = np.sort(np.append(s, 0.0))  # always include O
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
    x = np.union1d(np.linspace(lo[0], hi[0], n), [0.0])  # O lies on the middle slice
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
    """Points of the nominal machine at pose p (docs/math.md#machine-model): A_i, B_i, B_ij, C_i, C_ij, guide ends."""
    R = m.leg_frames
    a, r, d = m.a, m.r, m.d
    rho = m.inverse_kinematics(p)
    e1, e2 = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    out = {
        "P": np.asarray(p, float),
        "A": [],
        "B": [],
        "Bj": [],
        "C": [],
        "Cj": [],
        "u": [],
        "w": [],
        "rho": rho,
        "stroke": stroke(m)[1],
    }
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
    return {
        "start of stroke (default)": float(m.a),
        "rho_i = 0 at O": float(m.a) - r_o,
        "rho_i = 0 at Q2": float(m.a) - r_q2,
    }


def stroke(m):
    """The exact range of the joint coordinates rho over the cube: (min, max) over the three legs.

    Sampling cannot be trusted here: rho_i takes its minimum where the two coordinates across its
    guide are zero, inside a face of the cube, not at a corner. The method cannot miss an
    extremum: with q = p + c_i - a_i (affine in p), rho_i = u_i . q -/+ sqrt(L^2 - |q_perp|^2) is a
    linear function plus a concave (or, on the other branch, convex) one, so on the box it is
    concave or convex. Its extremum on the convex side is at a vertex (the 8 corners are
    evaluated), and on the other side it is the unique local optimum, which bounded L-BFGS-B
    reaches from the best of a 5^3 grid (docs/math.md#stroke)."""
    from scipy.optimize import minimize

    lo, hi = (np.asarray(b, float) for b in m.workspace)
    axes, G = cube_grid(m, 5)
    rho = m.inverse_kinematics(G)
    bounds = list(zip(lo, hi))
    best_lo, best_hi = float(rho.min()), float(rho.max())
    for i in range(3):
        for sign in (1.0, -1.0):  # minimise rho_i, then maximise it
            start = G[np.argmin(sign * rho[:, i])]
            res = minimize(
                lambda p, i=i, sign=sign: sign * float(m.inverse_kinematics(p)[i]),
                start,
                method="L-BFGS-B",
                bounds=bounds,
                options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 200},
            )
            value = float(m.inverse_kinematics(np.clip(res.x, lo, hi))[i])
            if sign > 0:
                best_lo = min(best_lo, value)
            else:
                best_hi = max(best_hi, value)
    return best_lo, best_hi


# ---- linkage method (figures 4-15) ---------------------------------------------------------------
def linkage(m, S: Settings):
    axes, G = cube_grid(m, S.grid_n)
    C = m.linkage_sensitivity(G)  # (N, 3, 18)
    s, D = diagonal(m, S.diag_n)
    Cd = m.linkage_sensitivity(D)
    out = {
        "grid_n": S.grid_n,
        "grid": G,
        "mean_abs": np.abs(C).mean(axis=0),  # (3, 18): mean |C_mk|
        "mean_norm": np.linalg.norm(C, axis=1).mean(axis=0),  # (18,): mean |C_:k|
        "global_grid": {
            "p": np.linalg.norm(C, axis=(1, 2)),  # |C|_F
            "px": np.linalg.norm(C[:, 0], axis=1),
            "py": np.linalg.norm(C[:, 1], axis=1),
            "pz": np.linalg.norm(C[:, 2], axis=1),
        },
        "s": s,
        "diag": D,
        "C_diag": Cd,
        "at": {k: m.linkage_sensitivity(m.points[k]) for k in POSES},
    }
    out["global_diag"] = {
        "p": np.linalg.norm(Cd, axis=(1, 2)),
        "px": np.linalg.norm(Cd[:, 0], axis=1),
        "py": np.linalg.norm(Cd[:, 1], axis=1),
        "pz": np.linalg.norm(Cd[:, 2], axis=1),
    }
    return out


# ---- differential vector method (figures 21-22) ------------------------------------------------
def dvm(m, S: Settings):
    s, D = diagonal(m, S.diag_n)
    return {
        "s": s,
        "diag": D,
        "mu": m.mu(D),
        "nu": m.nu(D),
        "nu_small": m.nu_small_angle(D),
        "vtf": m.velocity_transmission_factors(D),
        "at": {k: {"mu": m.mu(m.points[k]), "nu": m.nu(m.points[k]), "dvm": m.dvm(m.points[k])} for k in POSES},
    }


def vtf_over_cube(m, S: Settings):
    axes, G = cube_grid(m, S.grid_n)
    v = m.velocity_transmission_factors(G)
    return {
        "min": float(v.min()),
        "max": float(v.max()),
        "at": {k: m.velocity_transmission_factors(m.points[k]) for k in POSES},
    }


# ---- tolerance analysis (figures 23-26, Table 1) -------------------------------------------------
def worst_case_diagonal(m, S: Settings):
    s, D = diagonal(m, S.diag_n)
    out = {"s": s}
    for ps in ("raw", "paper"):
        w = m.worst_case(D, tolerances(ps))
        out[ps] = {
            "position": np.asarray(w.position),
            "orientation": np.asarray(w.orientation),
            "position_bounds": np.asarray(w.position_bounds),
            "orientation_bounds": np.asarray(w.orientation_bounds),
        }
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
        r = m.monte_carlo(
            p,
            tol,
            n=S.mc_n,
            seed=S.seed,
            threads=S.threads,
            model="linear",
            position=tp,
            orientation=to,
            bins=S.mc_bins,
        )
        t_mc = time.perf_counter() - t0
        cp, co = m.probability(p, tol, position=tp, orientation=to)
        ep, dp_ = r.histogram_position
        eo, do_ = r.histogram_orientation
        qp, qo = r.quantile(0.9999)
        gp = np.linspace(0.0, 1.15 * qp, S.pdf_points)
        go = np.linspace(0.0, 1.15 * qo, S.pdf_points)
        Fp, Fo = closed_form_cdf(m, p, tol, gp, go)
        out["poses"][k] = {
            "mc_p_position": r.p_position,
            "mc_se_position": r.se_position,
            "mc_p_orientation": r.p_orientation,
            "mc_se_orientation": r.se_orientation,
            "cf_p_position": cp,
            "cf_p_orientation": co,
            "mean": r.mean,
            "std": r.std,
            "q99": r.quantile(0.99),
            "n": r.n,
            "n_failed": r.n_failed,
            "hist_position": (ep, dp_),
            "hist_orientation": (eo, do_),
            "cdf_position": (gp, Fp),
            "cdf_orientation": (go, Fo),
            "pdf_position": (gp, pdf_from_cdf(gp, Fp)),
            "pdf_orientation": (go, pdf_from_cdf(go, Fo)),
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
        rows.append(
            (
                float(a),
                mu * DEG,
                one_leg_linear,
                float(np.linalg.norm(dp1)),
                float(np.linalg.norm(dp3)),
                float(m.inverse_kinematics(q2)[0]),
                frac,
                mq1[MU_NAMES.index("dthAz")],
                mq1[MU_NAMES.index("dgy")],
                float(m.inverse_kinematics(m.Q1)[0]),
            )
        )
    arr = np.array(rows)
    return {
        "a": arr[:, 0],
        "mu_1deg": arr[:, 1],
        "one_leg_linear": arr[:, 2],
        "one_leg_exact": arr[:, 3],
        "three_legs_exact": arr[:, 4],
        "rho_q2": arr[:, 5],
        "frac_top2": arr[:, 6],
        "mu_dthAz_q1": arr[:, 7],
        "mu_dgy_q1": arr[:, 8],
        "rho_q1": arr[:, 9],
    }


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
        out[ps] = {
            "position": np.array(pos),
            "orientation": np.array(ori),
            "position_bounds": np.array(pb),
            "orientation_bounds": np.array(ob),
        }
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
    out["rms"] = np.sqrt(np.mean(diff**2, axis=-1))
    out["rms_position"] = np.sqrt(np.mean(diff[..., :3] ** 2, axis=-1))
    out["rms_orientation"] = np.sqrt(np.mean(diff[..., 3:] ** 2, axis=-1))
    se = np.sqrt(ref * (1 - ref) / paper.TABLE1_SAMPLES)  # binomial SE of the paper's own sampling
    out["chi2"] = np.sum((diff / se) ** 2, axis=-1)
    out["within_2se"] = np.sum(np.all(np.abs(diff / se) <= 2, axis=-1))  # conventions matching all six
    out["best"] = _best(out, "rms")
    out["best_position"] = _best(out, "rms_position")
    out["best_orientation"] = _best(out, "rms_orientation")
    return out


def _best(G, key):
    js, jk, ia = np.unravel_index(np.argmin(G[key]), G[key].shape)
    return {
        "set": G["sets"][js],
        "k_sigma": float(G["k"][jk]),
        "a": float(G["a"][ia]),
        "rms": float(G["rms"][js, jk, ia]),
        key: float(G[key][js, jk, ia]),
        "P": G["P"][js, jk, ia].copy(),
        "chi2": float(G["chi2"][js, jk, ia]),
        "at_range_edge": bool(ia in (0, len(G["a"]) - 1) and G["a"].size > 1),
    }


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
    kw = dict(
        n=S.lin_samples, seed=S.seed, threads=S.threads, keep_samples=True, position=None, orientation=None, bins=20
    )
    lin = m.monte_carlo(p, tol, model="linear", gaussian_shortcut=False, **kw)
    ex = m.monte_carlo(p, tol, model="exact", **kw)
    a, b = np.asarray(lin.samples), np.asarray(ex.samples)
    ok = np.ones(len(a), bool)
    if ex.n_failed:
        ok[np.asarray(ex.failed_indices, int)] = False
    a, b = a[ok], b[ok]
    npl, nol = np.linalg.norm(a[:, :3], axis=1), np.linalg.norm(a[:, 3:], axis=1)
    npe, noe = np.linalg.norm(b[:, :3], axis=1), np.linalg.norm(b[:, 3:], axis=1)
    rms = lambda v: float(np.sqrt(np.mean(v**2)))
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


def cube_maps(m, m_closest, S: Settings, tol_closest):  # noqa: C901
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
    fields = {
        "wc_position": np.asarray(w.position),
        "wc_orientation_deg": np.asarray(w.orientation) / DEG,
        "p_position_default": np.asarray(pd),
        "p_orientation_default": np.asarray(od),
        "p_position_closest": np.asarray(pc),
        "p_orientation_closest": np.asarray(oc),
    }
    out = {"z": zs, "x": x, "y": y, "cube_n": S.cube_n, "slice_n": len(x), "extremes": {}, "maps": {}}
    for k, v in fields.items():
        out["maps"][k] = v[n0:].reshape(3, len(x), len(y))
        out["extremes"][k] = argext(v, allp)
    return out


# ---- Table 1 bounded: Anderson's inequality ----------------------------------------------------
MEASURES = ("norm", "max-abs")
LEG_CASES = {"three legs": (1, 2, 3), "leg 1 only": (1,)}


def _jacobian(m, pose, parameters, quantity):
    """(J, labels): the linear map of the error parameters to dp (mm) or dtheta (rad) at pose."""
    d = m.dvm(pose)
    if parameters == "paper":
        return (
            (d.J, pkmsens.POSITION_PARAMETERS)
            if quantity == "position"
            else (d.J_theta, pkmsens.ORIENTATION_PARAMETERS)
        )
    return (d.J_raw if quantity == "position" else d.J_theta_raw), pkmsens.RAW_PARAMETERS


_SPHERE = {}


def _sphere_rule(r: int, n: int = 64):
    """Points u on the unit sphere S^(r-1) and weights (summing to 1) for r = 2, 3."""
    if (r, n) not in _SPHERE:
        if r == 2:
            phi = (np.arange(4096) + 0.5) * (2 * np.pi / 4096)
            _SPHERE[r, n] = (np.column_stack([np.cos(phi), np.sin(phi)]), np.full(4096, 1 / 4096))
        else:
            c, wc = np.polynomial.legendre.leggauss(n)
            nphi = 2 * n
            phi = (np.arange(nphi) + 0.5) * (2 * np.pi / nphi)
            C, PHI = np.meshgrid(c, phi, indexing="ij")
            S = np.sqrt(1 - C**2)
            u = np.column_stack([(S * np.cos(PHI)).ravel(), (S * np.sin(PHI)).ravel(), C.ravel()])
            w = np.repeat(wc / 2, nphi) / nphi
            _SPHERE[r, n] = (u, w)
    return _SPHERE[r, n]


def p_inside_box(cov, t, n: int = 64):
    """P(max_i |x_i| <= t) for x ~ N(0, cov), cov (3, 3) positive semi-definite, any rank.

    With x = L z (z standard normal of the rank r of cov) and z = R u (u uniform on the sphere,
    R ~ chi_r), the box holds the segment R <= rho(u) = min_i t / |(L u)_i| of each direction, so
    P = E_u[F_chi_r(rho(u))]: a deterministic product rule on the sphere (Gauss-Legendre in cos theta,
    midpoint in phi), accurate to about 1e-5 (the integrand has kinks where two faces meet)."""
    from scipy import special

    lam, V = np.linalg.eigh(0.5 * (cov + cov.T))
    keep = lam > 1e-12 * max(float(lam.max()), 1e-300)
    if not np.any(keep):
        return 1.0
    L = V[:, keep] * np.sqrt(lam[keep])  # (3, r)
    r = L.shape[1]
    if r == 1:
        return float(special.erf(t / np.max(np.abs(L)) / np.sqrt(2)))
    u, w = _sphere_rule(r, n)
    with np.errstate(divide="ignore"):
        rho = np.min(t / np.abs(u @ L.T), axis=1)
    rho = np.minimum(rho, 40.0)
    if r == 2:
        F = -np.expm1(-0.5 * rho**2)  # chi_2 CDF
    else:
        F = special.erf(rho / np.sqrt(2)) - np.sqrt(2 / np.pi) * rho * np.exp(-0.5 * rho**2)  # chi_3 CDF
    return float(np.clip(np.sum(w * F), 0.0, 1.0))


def _p_inside(m, pose, parameters, quantity, measure, sigma, t, n=64):
    """P(|x| <= t) (norm: the library's closed form) or P(max |x_i| <= t) (max-abs) at pose for
    independent normal errors with standard deviations sigma (dict label -> mm or rad)."""
    labels = pkmsens.POSITION_PARAMETERS if parameters == "paper" else pkmsens.RAW_PARAMETERS
    vals = np.array([sigma.get(lab, 0.0) for lab in labels])
    if measure == "norm":
        tol = pkmsens.Tolerances(values=vals, parameters=parameters, k_sigma=1.0, distribution="normal")
        pp, po = m.probability(
            pose,
            tol,
            position=t if quantity == "position" else 0.0,
            orientation=t if quantity == "orientation" else 0.0,
        )
        return pp if quantity == "position" else po
    J, jl = _jacobian(m, pose, parameters, quantity)
    sj = np.array([sigma.get(lab, 0.0) for lab in jl])
    return p_inside_box((J * sj**2) @ J.T, t, n)


def anderson_bound(m, parameters, quantity, measure, legs, pose, target, t):
    """The largest P(error at pose inside the threshold t) that normal errors can give while P at O
    equals target (the paper's value at O); docs/math.md#paper-reproduction.

    At O only a few kinds of error move (position) or turn (orientation) the platform: those with a
    non-zero column of J at O ("active" kinds). Their variances (one per kind, equal on the perturbed
    legs, in any ratio) enter the covariance at O only through one sum, because every active column
    at O has the same direction on a leg; so P_O = target fixes that sum and leaves the ratio free.
    Every other error is independent, centred and normal, so by Anderson's inequality adding it can
    only lower P(x in K) for a convex set K symmetric about 0 (the ball of the norm, the cube of the
    max-abs component). The largest P at pose over the ratio (searched on the simplex: its vertices,
    random points, then Nelder-Mead) is therefore the most that any normal convention matching P_O
    can give at pose."""
    from scipy import optimize

    pose_xyz = m.points[pose] if isinstance(pose, str) else np.asarray(pose, float)
    JO, labels = _jacobian(m, m.O, parameters, quantity)
    kinds = list(dict.fromkeys(lab[:-1] for lab in labels))
    cols = {k: [labels.index(f"{k}{i}") for i in legs] for k in kinds}
    active = [k for k in kinds if np.max(np.abs(JO[:, cols[k]])) > 1e-9]
    c2 = {k: float(np.sum(JO[:, cols[k]] ** 2)) / len(legs) for k in active}  # variance at O per unit sigma^2
    shape = JO[:, cols[active[0]]] @ JO[:, cols[active[0]]].T / c2[active[0]]
    same = all(np.allclose(JO[:, cols[k]] @ JO[:, cols[k]].T / c2[k], shape, atol=1e-9) for k in active)

    def sigmas(w, s):
        w = np.abs(np.asarray(w, float))
        w = w / w.sum()
        return {f"{k}{i}": float(np.sqrt(s * wk / c2[k])) for wk, k in zip(w, active) for i in legs}

    n = len(active)
    even = np.full(n, 1.0 / n)
    x = optimize.brentq(
        lambda x: _p_inside(m, m.O, parameters, quantity, measure, sigmas(even, np.exp(x)), t) - target,
        np.log(1e-8 * t * t),
        np.log(10 * t * t),
        xtol=1e-8,
    )
    s = float(np.exp(x))

    def P(w):
        return _p_inside(m, pose_xyz, parameters, quantity, measure, sigmas(w, s), t)

    starts = [np.eye(n)[i] for i in range(n)] + [even]
    starts += list(np.random.default_rng(0).dirichlet(np.ones(n), 4 if n > 1 else 0))
    vals = [P(w) for w in starts]
    best_w, best = np.asarray(starts[int(np.argmax(vals))], float), float(max(vals))
    if n > 1:
        r = optimize.minimize(
            lambda z: -P(z), best_w + 1e-3, method="Nelder-Mead", options=dict(xatol=1e-4, fatol=1e-7, maxiter=30 * n)
        )
        if -r.fun > best:
            best, best_w = float(-r.fun), np.abs(r.x) / np.abs(r.x).sum()
    sig = sigmas(best_w, s)
    best = _p_inside(m, pose_xyz, parameters, quantity, measure, sig, t, 192)  # the optimum, finely
    return {
        "bound": best,
        "active": active,
        "weights": dict(zip(active, best_w)),
        "sigma": {k: sig[f"{k}{legs[0]}"] for k in active},
        "sigma_labels": sig,
        "same_shape_at_O": bool(same),
        "variance_scale_O": s,
        "vertex_values": dict(zip(active, vals[:n])),
        "p_O": _p_inside(m, m.O, parameters, quantity, measure, sig, t, 192),
    }


def paper_se(p: float) -> float:
    """Binomial standard error of one of the paper's Table 1 values (its ~3000 samples)."""
    return float(np.sqrt(p * (1 - p) / paper.TABLE1_SAMPLES))


def table1_bounds(m):
    """Anderson bounds at Q1 and Q2 for both parameter sets, both quantities, both measures and both
    leg cases, each beside the paper's value (list of dicts). ``bound`` matches the paper's P at O
    exactly; ``bound_2se`` matches P at O raised by two of its standard errors (the paper's values
    are estimates from ~3000 samples; a larger P at O allows a larger P elsewhere), so a value
    below ``paper - 2 se`` is excluded whatever the paper's sampling error was."""
    rows = []
    tp, to = threshold_position(), threshold_orientation()
    for parameters in PARAMETER_SETS:
        for quantity, t, ref in (
            ("position", tp, paper.TABLE1_POSITION),
            ("orientation", to, paper.TABLE1_ORIENTATION),
        ):
            target_2se = min(ref[1] + 2 * paper_se(ref[1]), 1 - 1e-6)
            for measure in MEASURES:
                for case, legs in LEG_CASES.items():
                    for pose in ("Q1", "Q2"):
                        b = anderson_bound(m, parameters, quantity, measure, legs, pose, ref[1], t)
                        b2 = anderson_bound(m, parameters, quantity, measure, legs, pose, target_2se, t)
                        pv = ref[POSES.index(pose)]
                        b.update(
                            parameters=parameters,
                            quantity=quantity,
                            measure=measure,
                            legs=case,
                            pose=pose,
                            paper=pv,
                            paper_se=paper_se(pv),
                            paper_O=ref[1],
                            paper_O_2se=target_2se,
                            bound_2se=b2["bound"],
                            threshold=t,
                            excluded=bool(b2["bound"] < pv - 2 * paper_se(pv)),
                            margin_se=float((pv - 2 * paper_se(pv) - b2["bound"]) / paper_se(pv)),
                        )
                        rows.append(b)
    return rows


PARAMETER_SETS = ("raw", "paper")


def p_inside_ball(cov, t, n: int = 64):
    """P(|x| <= t) for x ~ N(0, cov) (3, 3), any rank, by the same sphere rule as p_inside_box
    (rho(u) = t / |L u|; the integrand is smooth, so the rule is accurate to round-off)."""
    from scipy import special

    lam, V = np.linalg.eigh(0.5 * (cov + cov.T))
    keep = lam > 1e-12 * max(float(lam.max()), 1e-300)
    if not np.any(keep):
        return 1.0
    L = V[:, keep] * np.sqrt(lam[keep])
    r = L.shape[1]
    if r == 1:
        return float(special.erf(t / np.linalg.norm(L) / np.sqrt(2)))
    u, w = _sphere_rule(r, n)
    with np.errstate(divide="ignore"):
        rho = np.minimum(t / np.linalg.norm(u @ L.T, axis=1), 40.0)
    F = (
        -np.expm1(-0.5 * rho**2)
        if r == 2
        else (special.erf(rho / np.sqrt(2)) - np.sqrt(2 / np.pi) * rho * np.exp(-0.5 * rho**2))
    )
    return float(np.clip(np.sum(w * F), 0.0, 1.0))


def p_inside_ball_many(cov, ts, n: int = 48):
    """p_inside_ball(cov, t) for every t of ts (one sphere rule for all)."""
    from scipy import special

    ts = np.asarray(ts, float)
    lam, V = np.linalg.eigh(0.5 * (cov + cov.T))
    keep = lam > 1e-12 * max(float(lam.max()), 1e-300)
    if not np.any(keep):
        return np.ones_like(ts)
    L = V[:, keep] * np.sqrt(lam[keep])
    r = L.shape[1]
    if r == 1:
        return special.erf(ts / np.linalg.norm(L) / np.sqrt(2))
    u, w = _sphere_rule(r, n)
    rho = np.minimum(ts[:, None] / np.linalg.norm(u @ L.T, axis=1)[None, :], 40.0)
    F = (
        -np.expm1(-0.5 * rho**2)
        if r == 2
        else (special.erf(rho / np.sqrt(2)) - np.sqrt(2 / np.pi) * rho * np.exp(-0.5 * rho**2))
    )
    return np.clip(F @ w, 0.0, 1.0)


def _tol_vector(labels, legs, scale_len, scale_ang):
    return np.array(
        [
            (scale_ang if (is_angle(lab)) else scale_len)
            if int(lab[-1]) in legs
            else 0.0
            for lab in labels
        ]
    )


def widened_conventions(S: Settings, a_values):
    """Table 1 under every convention family tried (list of dicts, one per family, with its best
    member and its RMS distance to the paper's six values). Families: normal sigma = t/k (k from
    0.5) with the norm or the max-abs component, three legs or leg 1 only, both parameter sets, the
    linkage model C for the position row; uniform +-t (Monte Carlo of the linear model)."""
    ref = np.array(paper.TABLE1_POSITION + paper.TABLE1_ORIENTATION)
    tl, ta = paper.TOL_LENGTH_MM, paper.TOL_ANGLE_DEG * DEG
    tp, to = threshold_position(), threshold_orientation()
    ks = np.asarray(S.k_wide, float)
    rng = np.random.default_rng(S.seed)
    fams = {}
    for a in a_values:
        m = pkmsens.Orthoglide(a=float(a))
        jac = {}
        for pose in POSES:
            d = m.dvm(m.points[pose])
            jac[pose] = {
                "raw": (d.J_raw, d.J_theta_raw, pkmsens.RAW_PARAMETERS, pkmsens.RAW_PARAMETERS),
                "paper": (d.J, d.J_theta, pkmsens.POSITION_PARAMETERS, pkmsens.ORIENTATION_PARAMETERS),
                "C": m.linkage_sensitivity(m.points[pose]),
            }
        for ps in ("raw", "paper"):
            for legs_name, legs in LEG_CASES.items():
                tpos = {pose: _tol_vector(jac[pose][ps][2], legs, tl, ta) for pose in POSES}
                tori = {pose: _tol_vector(jac[pose][ps][3], legs, tl, ta) for pose in POSES}
                for measure in MEASURES:
                    fn = p_inside_ball if measure == "norm" else p_inside_box
                    key = ("normal", ps, measure, legs_name, "J")
                    for k in ks:
                        P = [fn((jac[p][ps][0] * (tpos[p] / k) ** 2) @ jac[p][ps][0].T, tp) for p in POSES]
                        P += [fn((jac[p][ps][1] * (tori[p] / k) ** 2) @ jac[p][ps][1].T, to) for p in POSES]
                        fams.setdefault(key, []).append(
                            (float(np.sqrt(np.mean((np.array(P) - ref) ** 2))), f"k = {k:g}, a = {a:.0f}", P)
                        )
                # uniform +-t, Monte Carlo of the linear model (norm and max-abs)
                n = S.uniform_n
                P = {"norm": [], "max-abs": []}
                for q in (0, 1):
                    for p in POSES:
                        J = jac[p][ps][q]
                        t_ = (tpos if q == 0 else tori)[p]
                        E = rng.uniform(-1.0, 1.0, size=(n, len(t_))) * t_
                        X = E @ J.T
                        thr = tp if q == 0 else to
                        P["norm"].append(float(np.mean(np.linalg.norm(X, axis=1) <= thr)))
                        P["max-abs"].append(float(np.mean(np.max(np.abs(X), axis=1) <= thr)))
                for measure in MEASURES:
                    fams.setdefault(("uniform ±t", ps, measure, legs_name, "J"), []).append(
                        (float(np.sqrt(np.mean((np.array(P[measure]) - ref) ** 2))), f"a = {a:.0f}", P[measure])
                    )
        # the linkage model C (position only): 18 length parameters of tolerance 0.05 mm
        for legs_name, legs in LEG_CASES.items():
            tv = np.array([tl if (j // 6 + 1) in legs else 0.0 for j in range(18)])
            for measure in MEASURES:
                fn = p_inside_ball if measure == "norm" else p_inside_box
                for k in ks:
                    P = [fn((jac[p]["C"] * (tv / k) ** 2) @ jac[p]["C"].T, tp) for p in POSES]
                    fams.setdefault(("normal", "linkage (18)", measure, legs_name, "C"), []).append(
                        (float(np.sqrt(np.mean((np.array(P) - ref[:3]) ** 2))), f"k = {k:g}", P + [np.nan] * 3)
                    )
    out = []
    for (dist, ps, measure, legs_name, model), vals in fams.items():
        best = min(vals, key=lambda v: v[0])
        out.append(
            {
                "distribution": dist,
                "parameters": ps,
                "measure": measure,
                "legs": legs_name,
                "model": model,
                "tried": len(vals),
                "best": best[1],
                "rms": best[0],
                "P": best[2],
            }
        )
    return out


# ---- statement 12: does a bound met at Q1 and Q2 hold over all of C_u? --------------------------
def coefficient_quantities(m, P):
    """Per pose (N, 3) the quantities whose maximum over C_u statement 12 compares with Q2, and their labels:
    the 54 coefficients |dp_m/dq_k| of C (docs/math.md#linkage-method), the 18 column norms |C_:k|, the
    per-axis linkage worst case sum_k t|C_mk| (t = 0.05 mm on the 18 lengths) and the per-axis worst case
    of the 60 raw errors sum_k t_k|J_mk| (0.05 mm, 0.03 deg; docs/math.md#worst-case)."""
    P = np.atleast_2d(np.asarray(P, float))
    C = m.linkage_sensitivity(P)
    J = m.raw_jacobian(P)[:, :3, :]
    t_raw = np.asarray(tolerances("raw").values, float)
    cols = [np.abs(C).reshape(len(P), 54), np.linalg.norm(C, axis=1)]
    cols.append(paper.TOL_LENGTH_MM * np.abs(C).sum(axis=2))
    cols.append(np.abs(J) @ t_raw)
    labels, kinds = [], []
    LK = pkmsens.LINKAGE_PARAMETERS
    for mi, ax in enumerate("xyz"):
        for k, lab in enumerate(LK):
            labels.append(f"|dp_{ax}/d{lab}|")
            kinds.append("own-leg coefficient" if k // 6 == mi else "cross-leg coefficient")
    labels += [f"|dp/d{lab}|" for lab in LK]
    kinds += ["column norm"] * 18
    labels += [f"worst |dp_{ax}|, linkage (18)" for ax in "xyz"]
    kinds += ["per-axis worst case"] * 3
    labels += [f"worst |dp_{ax}|, raw (60)" for ax in "xyz"]
    kinds += ["per-axis worst case"] * 3
    return np.hstack(cols), labels, kinds


def coefficient_maxima(m, n=11, top=2, rounds=6):
    """The maximum over C_u of each quantity of coefficient_quantities, where it is, and its value at Q2.

    The search samples (it is not a proof): the uniform n^3 grid of the cube (bounds included), then, from
    the `top` best local maxima of each quantity on the grid, a zoom search (a 5^3 grid of half-width one
    grid step around the best point so far, clipped to the cube, the half-width divided by 2.5 each round).
    A peak narrower than a grid step could be missed; the tests compare with a denser grid and an
    independent numpy implementation of C = -A^-1 B."""
    from scipy import ndimage

    lo, hi = (np.asarray(b, float) for b in m.workspace)
    axes, G = cube_grid(m, n)
    V, labels, kinds = coefficient_quantities(m, G)
    nq = V.shape[1]
    vq2 = coefficient_quantities(m, m.Q2)[0][0]
    vq1 = coefficient_quantities(m, m.Q1)[0][0]
    step = (hi - lo) / (n - 1)
    best_v = V.max(axis=0)
    best_p = G[V.argmax(axis=0)].copy()
    starts = []  # (quantity, start pose)
    for q in range(nq):
        cube = V[:, q].reshape(n, n, n)
        peak = (cube >= ndimage.maximum_filter(cube, size=3, mode="nearest")).ravel()
        idx = np.flatnonzero(peak)
        idx = idx[np.argsort(-V[idx, q])][:top]
        starts += [(q, G[i].copy()) for i in idx]
    qs = np.array([s[0] for s in starts])
    cur = np.array([s[1] for s in starts])
    curv = V[[int(np.flatnonzero((G == c).all(axis=1))[0]) for c in cur], qs]
    off = np.stack(np.meshgrid(*[np.linspace(-1, 1, 5)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    h = step.copy()
    for _ in range(rounds):
        pts = np.clip(cur[:, None, :] + off[None, :, :] * h, lo, hi)  # (S, 125, 3)
        vals = coefficient_quantities(m, pts.reshape(-1, 3))[0].reshape(len(cur), len(off), nq)
        v = vals[np.arange(len(cur)), :, qs]  # (S, 125)
        j = v.argmax(axis=1)
        better = v[np.arange(len(cur)), j] > curv
        cur[better] = pts[np.arange(len(cur)), j][better]
        curv[better] = v[np.arange(len(cur)), j][better]
        h = h / 2.5
    for s, q in enumerate(qs):
        if curv[s] > best_v[q]:
            best_v[q], best_p[q] = curv[s], cur[s]
    scale = np.maximum(best_v, 1e-12)
    at_q2 = best_v <= vq2 + 1e-9 * scale
    return {
        "labels": labels,
        "kinds": kinds,
        "max": best_v,
        "argmax": best_p,
        "grid_max": V.max(axis=0),
        "at_Q2": vq2,
        "at_Q1": vq1,
        "peaks_at_Q2": at_q2,
        "n": n,
        "method": f"sampled: {n}^3 grid of C_u, then a zoom search from the {top} best grid local maxima of each "
        "quantity (not a proof: a peak narrower than a grid step could be missed)",
    }


# ---- Table 1 under the shared-draw reading: one draw per parameter type, shared by the three legs ------------
def shared_jacobian(m, pose, parameters, quantity, dvm=None):
    """(J_s, kinds): the linear map of one draw per kind of error, the same on the three legs (the paper's
    epsilon_q(1,2,3)k notation read literally), to dp (mm) or dtheta (rad): J_s[:, k] = sum_i J[:, k_i]."""
    if dvm is None:
        J, labels = _jacobian(m, pose, parameters, quantity)
    elif parameters == "paper":
        J, labels = (
            (dvm.J, pkmsens.POSITION_PARAMETERS)
            if quantity == "position"
            else (dvm.J_theta, pkmsens.ORIENTATION_PARAMETERS)
        )
    else:
        J, labels = (dvm.J_raw if quantity == "position" else dvm.J_theta_raw), pkmsens.RAW_PARAMETERS
    kinds = list(dict.fromkeys(lab[:-1] for lab in labels))
    cols = [J[:, [labels.index(f"{k}{i}") for i in (1, 2, 3)]].sum(axis=1) for k in kinds]
    return np.stack(cols, axis=1), kinds


def _p_cov(cov, t, measure, n=64):
    return p_inside_ball(cov, t, n) if measure == "norm" else p_inside_box(cov, t, n)


def shared_draw_bound(m, parameters, quantity, measure, pose, target, t):
    """The largest P(error at pose inside t) of any normal shared-draw convention whose P at O equals target.

    As anderson_bound (docs/math.md#paper-reproduction), with one draw per kind shared by the three legs: at O
    the kinds that act ("active") all act along one direction ((1, 1, 1) for position, (1, 1, -1) for
    orientation), so P at O fixes one sum of their variances and leaves the ratio free; every other kind is an
    independent centred normal and by Anderson's inequality can only lower P at pose. The ratio is searched
    on the simplex (vertices, random points, Nelder-Mead)."""
    from scipy import optimize

    JO, kinds = shared_jacobian(m, m.O, parameters, quantity)
    JP, _ = shared_jacobian(m, m.points[pose] if isinstance(pose, str) else pose, parameters, quantity)
    act = [j for j in range(len(kinds)) if np.linalg.norm(JO[:, j]) > 1e-9]
    c2 = np.array([float(JO[:, j] @ JO[:, j]) for j in act])
    d0 = JO[:, act[0]] / np.sqrt(c2[0])
    same = all(abs(abs(float(JO[:, j] @ d0)) / np.sqrt(float(JO[:, j] @ JO[:, j])) - 1) < 1e-9 for j in act)

    def cov(J, w, s):
        w = np.abs(np.asarray(w, float))
        w = w / w.sum()
        var = s * w / c2
        A_ = J[:, act] * var
        return A_ @ J[:, act].T

    n = len(act)
    even = np.full(n, 1.0 / n)
    x = optimize.brentq(
        lambda x: _p_cov(cov(JO, even, np.exp(x)), t, measure) - target, np.log(1e-8 * t * t), np.log(10 * t * t)
    )
    s = float(np.exp(x))

    def P(w):
        return _p_cov(cov(JP, w, s), t, measure)

    starts = [np.eye(n)[i] for i in range(n)] + [even] + list(np.random.default_rng(0).dirichlet(np.ones(n), 4))
    vals = [P(w) for w in starts]
    best_w, best = np.asarray(starts[int(np.argmax(vals))], float), float(max(vals))
    if n > 1:
        r = optimize.minimize(
            lambda z: -P(z), best_w + 1e-3, method="Nelder-Mead", options=dict(xatol=1e-4, fatol=1e-7, maxiter=30 * n)
        )
        if -r.fun > best:
            best, best_w = float(-r.fun), np.abs(r.x) / np.abs(r.x).sum()
    best_w = np.abs(best_w) / np.abs(best_w).sum()
    return {
        "bound": _p_cov(cov(JP, best_w, s), t, measure, 192),
        "active": [kinds[j] for j in act],
        "weights": dict(zip([kinds[j] for j in act], best_w)),
        "sigma": {kinds[j]: float(np.sqrt(s * wk / c2[i])) for i, (j, wk) in enumerate(zip(act, best_w))},
        "p_O": _p_cov(cov(JO, best_w, s), t, measure, 192),
        "same_direction_at_O": bool(same),
    }


def shared_draw_bounds(m):
    """shared_draw_bound at Q1 and Q2 for both parameter sets, both quantities and both measures (list of dicts)."""
    rows = []
    tp, to = threshold_position(), threshold_orientation()
    for parameters in PARAMETER_SETS:
        for quantity, t, ref in (
            ("position", tp, paper.TABLE1_POSITION),
            ("orientation", to, paper.TABLE1_ORIENTATION),
        ):
            for measure in MEASURES:
                for pose in ("Q1", "Q2"):
                    b = shared_draw_bound(m, parameters, quantity, measure, pose, ref[1], t)
                    target_2se = min(ref[1] + 2 * paper_se(ref[1]), 1 - 1e-6)
                    b2 = shared_draw_bound(m, parameters, quantity, measure, pose, target_2se, t)["bound"]
                    pv = ref[POSES.index(pose)]
                    b.update(
                        parameters=parameters,
                        quantity=quantity,
                        measure=measure,
                        pose=pose,
                        paper=pv,
                        paper_se=paper_se(pv),
                        bound_2se=b2,
                        excluded=bool(b2 < pv - 2 * paper_se(pv)),
                        margin_se=float((pv - 2 * paper_se(pv) - b2) / paper_se(pv)),
                    )
                    rows.append(b)
    return rows


def shared_draw_fit(a_values, k_values):
    """Table 1 (closed form, norm measures) under the shared-draw reading with sigma = t/k on every kind, for
    both parameter sets, over k and a: the member closest to the paper's six values (RMS and chi^2 with the
    binomial SE of the paper's ~3000 samples). Returns the grid and the best member."""
    ref = np.array(paper.TABLE1_POSITION + paper.TABLE1_ORIENTATION)
    se = np.sqrt(ref * (1 - ref) / paper.TABLE1_SAMPLES)
    tl, ta = paper.TOL_LENGTH_MM, paper.TOL_ANGLE_DEG * DEG
    tp, to = threshold_position(), threshold_orientation()
    P = np.zeros((2, len(k_values), len(a_values), 6))
    cache = {}
    for ia, a in enumerate(a_values):
        m = pkmsens.Orthoglide(a=float(a))
        dvms = {pose: m.dvm(m.points[pose]) for pose in POSES}
        for js, ps in enumerate(PARAMETER_SETS):
            for jp, pose in enumerate(POSES):
                dv = dvms[pose]
                for q, t, off in (("position", tp, 0), ("orientation", to, 3)):
                    J, kinds = shared_jacobian(m, m.points[pose], ps, q, dvm=dv)
                    tv = np.array([ta if (is_angle(k)) else tl for k in kinds])
                    key = (js, jp, off)
                    if key in cache and np.allclose(cache[key][0], J, rtol=0, atol=1e-14):
                        P[js, :, ia, off + jp] = cache[key][1]  # orientation: J_theta does not depend on a
                        continue
                    # sigma = t/k: P(|x| <= t) with cov / k^2 is P(|x| <= k t) with cov
                    P[js, :, ia, off + jp] = p_inside_ball_many((J * tv**2) @ J.T, t * np.asarray(k_values, float))
                    cache[key] = (J, P[js, :, ia, off + jp].copy())
    diff = P - ref
    rms = np.sqrt(np.mean(diff**2, axis=-1))
    chi2 = np.sum((diff / se) ** 2, axis=-1)
    js, jk, ia = np.unravel_index(np.argmin(chi2), chi2.shape)
    jr = np.unravel_index(np.argmin(rms), rms.shape)
    return {
        "a": np.asarray(a_values, float),
        "k": np.asarray(k_values, float),
        "P": P,
        "rms": rms,
        "chi2": chi2,
        "best_chi2": {
            "set": PARAMETER_SETS[js],
            "k_sigma": float(k_values[jk]),
            "a": float(a_values[ia]),
            "rms": float(rms[js, jk, ia]),
            "chi2": float(chi2[js, jk, ia]),
            "P": P[js, jk, ia].copy(),
        },
        "best_rms": {
            "set": PARAMETER_SETS[jr[0]],
            "k_sigma": float(k_values[jr[1]]),
            "a": float(a_values[jr[2]]),
            "rms": float(rms[jr]),
            "chi2": float(chi2[jr]),
            "P": P[jr].copy(),
        },
        "within_2se": int(np.sum(np.all(np.abs(diff / se) <= 2, axis=-1))),
    }


def sampled_vertex_max(a_values, n=3000, seed=0):
    """Statement 8 explained by sampling: the largest |dp| (mm) and |dtheta| (rad) at Q2 over n random vertices
    e_k = +-t_k of the tolerance box of the paper's 33 parameters (18 for orientation; 0.05 mm, 0.03 deg), per a.
    A sampled maximum (a lower bound of the exact worst case, which is a vertex too: docs/math.md#worst-case)."""
    rng = np.random.default_rng(seed)
    tl, ta = paper.TOL_LENGTH_MM, paper.TOL_ANGLE_DEG * DEG

    def tvec(labels):
        return np.array([ta if (is_angle(lab)) else tl for lab in labels])

    tp, to = tvec(pkmsens.POSITION_PARAMETERS), tvec(pkmsens.ORIENTATION_PARAMETERS)
    col = [pkmsens.POSITION_PARAMETERS.index(lab) for lab in pkmsens.ORIENTATION_PARAMETERS]
    pos, ori = [], []
    for a in a_values:
        m = pkmsens.Orthoglide(a=float(a))
        d = m.dvm(m.Q2)
        S = rng.choice((-1.0, 1.0), size=(n, len(tp)))  # one sign vector per sample, shared by both quantities
        pos.append(float(np.max(np.linalg.norm((S * tp) @ d.J.T, axis=1))))
        ori.append(float(np.max(np.linalg.norm((S[:, col] * to) @ d.J_theta.T, axis=1))))
    return {"a": np.asarray(a_values, float), "position": np.array(pos), "orientation": np.array(ori), "n": n}


# ---- the designer's summary --------------------------------------------------------------------------------
PAIR_LABEL = "dl = dL1 - dL2"  # the bar-pair mismatch of a parallelogram: what turns the platform
TOOL_LENGTH_MM = 100.0  # the tool length of the summary's tool-tip effect of an orientation error


def variance_shares(m, pose, tol=None):
    """Share of the position and of the orientation variance at pose per kind of raw error (three legs summed),
    normal errors with tol's sigmas on the linear model. The two bars of a parallelogram turn the platform only
    by their difference (their columns of J_theta are opposite at every pose), so the orientation shares list
    their mismatch dl = dL1 - dL2 (whose variance is the sum of theirs); the position shares list dL1 and dL2."""
    tol = tol or tolerances("raw", 3.0)
    J6 = m.raw_jacobian(pose)
    sig = tol.sigma
    kinds = list(dict.fromkeys(lab[:-1] for lab in pkmsens.RAW_PARAMETERS))
    vp = dict.fromkeys(kinds, 0.0)
    vo = dict.fromkeys(kinds, 0.0)
    for j, lab in enumerate(pkmsens.RAW_PARAMETERS):
        vp[lab[:-1]] += float(np.sum(J6[:3, j] ** 2) * sig[j] ** 2)
        vo[lab[:-1]] += float(np.sum(J6[3:, j] ** 2) * sig[j] ** 2)
    vo[PAIR_LABEL] = vo.pop("dL1") + vo.pop("dL2")
    tp, to = sum(vp.values()), sum(vo.values())
    return {k: v / tp for k, v in vp.items()}, {k: v / to for k, v in vo.items()}


def ranked_with_ties(shares, n, tie=0.005):
    """The n largest shares, then every further one within `tie` of the n-th (ties are shown, not cut)."""
    order = sorted(shares, key=lambda k: -shares[k])
    top = order[:n]
    for k in order[n:]:
        if shares[top[-1]] - shares[k] <= tie:
            top.append(k)
    return top


def designer(m, S: Settings, requirement_mm=0.1, requirement_deg=0.05, probability=0.9973):
    """What the designer's summary needs: variance shares at Q2 (with ties), their dependence on a, quantiles,
    the tool-tip effect, the worst corners of C_u, and the allowable tolerances for a stated requirement from
    the synthesis (m.allocate_tolerances, docs/math.md#synthesis) for an uncalibrated machine (position and
    orientation) and once position is calibrated (orientation only)."""
    tol = tolerances("raw", 3.0)
    sp, so = variance_shares(m, m.Q2, tol)
    a_vals = sorted({500.0, *named_a(m).values()})  # rho_i = 0 at Q2 (about 158 mm), at O, the default, 500
    a_share = {}
    for a in a_vals:
        ma = pkmsens.Orthoglide(a=float(a))
        a_share[float(a)] = variance_shares(ma, ma.Q2, tol)[0]
    P3 = np.stack([m.points[k] for k in POSES])
    qp, qo = m.quantile(P3, tol, probability)
    lo, hi = m.workspace
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    w = m.worst_case(corners, tol)
    cqp, cqo = m.quantile(corners, tol, probability)
    alloc = {}
    for case, kw in (
        ("uncalibrated", dict(position=requirement_mm, orientation=requirement_deg * DEG)),
        ("position calibrated", dict(orientation=requirement_deg * DEG)),
    ):
        alloc[case] = m.allocate_tolerances(
            probability=probability, poses=corners, check_samples=2000 if S.quick else 20000, seed=S.seed, **kw
        )
    # The drawing-ready specification of the uncalibrated allocation: rounded down to R10 preferred
    # numbers and re-checked (closed form over a grid, exact-model Monte Carlo at the binding poses).
    spec = alloc["uncalibrated"].specification(rounding="R10", samples=2000 if S.quick else 20000, seed=S.seed)
    return {
        "shares_position": sp,
        "shares_orientation": so,
        "top_position": ranked_with_ties(sp, 4),
        "top_orientation": ranked_with_ties(so, 4),
        "a_share": a_share,
        "quantile_position": dict(zip(POSES, np.asarray(qp, float))),
        "quantile_orientation": dict(zip(POSES, np.asarray(qo, float))),
        "probability": probability,
        "tool_length": TOOL_LENGTH_MM,
        "corners": corners,
        "corner_worst_position": np.asarray(w.position, float),
        "corner_worst_orientation": np.asarray(w.orientation, float),
        "corner_quantile_position": np.asarray(cqp, float),
        "corner_quantile_orientation": np.asarray(cqo, float),
        "requirement_mm": requirement_mm,
        "requirement_deg": requirement_deg,
        "allocation": alloc,
        "specification": spec,
    }


# ---- the paper's results against the dimensions d, L, r and a ---------------------------------------------
DIMENSIONS = ("a", "d", "L", "r")


def dimension_sweep(m, factors):
    """The paper's main results as each dimension (a, d, L, r) is scaled by a factor, the others at the
    prototype's (the default a follows L and r as the start of the stroke, so L and r are varied with a held at
    the prototype's): exact worst case at Q2 (raw parameters), Table 1's probabilities at Q2 (stated
    convention), nu_dl at O (small-angle form: sqrt(3)/d in closed form, docs/math.md#sensitivity-indices) and
    mu_dthAy at Q2. A pose out of reach of a scaled machine gives NaN."""
    tol = tolerances("raw", 3.0)
    tp, to = threshold_position(), threshold_orientation()
    base = {k: float(v) for k, v in m.dimensions.items()}
    keys = ("wc_position", "wc_orientation", "p_position", "p_orientation", "nu_dl_O", "mu_dthAy_Q2", "value")
    out = {"factors": np.asarray(factors, float), "base": base}
    for dim in DIMENSIONS:
        rows = {k: [] for k in keys}
        for f in factors:
            dims = dict(base)
            dims[dim] = base[dim] * float(f)
            try:
                mm = pkmsens.Orthoglide(**dims)
                w = mm.worst_case(mm.Q2, tol)
                pp, po = mm.probability(mm.Q2, tol, position=tp, orientation=to)
                vals = (
                    float(w.position),
                    float(w.orientation),
                    float(pp),
                    float(po),
                    float(mm.nu_small_angle(mm.O)[NU_NAMES.index("dl")]),
                    float(mm.mu(mm.Q2)[MU_NAMES.index("dthAy")]),
                )
            except ValueError:
                vals = (np.nan,) * 6
            for k, v in zip(keys, (*vals, dims[dim])):
                rows[k].append(v)
        out[dim] = {k: np.array(v) for k, v in rows.items()}
    return out


# ---- calibration Monte Carlo with unmodelled effects (statement 10) ----------------------------------------
ALPHA_STEEL = 11.5e-6  # 1/K, thermal expansion of the bars
ORIENTATION_KINDS = ("dL1", "dL2", "dthAy", "dthBy", "dthCy", "db", "dc", "dthAx", "dthBx", "dthCx")


@dataclass
class Unmodelled:
    """What a real machine has and the 60-parameter model has not (all bounded or deterministic):
    joint play: each joint coordinate off by a uniform draw in +-play_mm at every pose; spherical-joint play:
    the platform off by a uniform draw in a ball of radius ball_mm; payload compliance: the platform sags by
    G G^T F / k (G = dP/drho, the actuators' stiffness k per leg, F the payload's weight along -z); thermal
    expansion: the bars lengthen by alpha L dT, dT drifting linearly over the measurements from 0 to drift_K
    and offset by a uniform U(0, drift_K) at use."""

    play_mm: float = 0.005
    ball_mm: float = 0.003
    payload_N: float = 20.0
    stiffness_N_per_mm: float = 2000.0
    drift_K: float = 2.0

    def describe(self) -> str:
        return (
            f"joint play ±{1000 * self.play_mm:g} µm per joint and {1000 * self.ball_mm:g} µm at the platform "
            f"(uniform, bounded), a {self.payload_N:g} N payload on actuators of {self.stiffness_N_per_mm:g} N/mm "
            f"(sag G G^T F / k), the bars' thermal expansion (alpha = {ALPHA_STEEL:g}/K, a drift of up to "
            f"{self.drift_K:g} K during the measurements and at use)"
        )


def _dp_drho(m, P, h=1e-4):
    """G = dP/drho (N, 3, 3) of the nominal machine, the inverse of drho/dP by central differences."""
    Mi = np.stack(
        [(m.inverse_kinematics(P + h * e) - m.inverse_kinematics(P - h * e)) / (2 * h) for e in np.eye(3)], axis=-1
    )
    return np.linalg.inv(Mi)


def _effects(m, rho, P, U: Unmodelled, rng, dT, J_bar):
    """Platform displacement (N, 3) of the unmodelled effects at commanded rho (P nominal poses)."""
    n = len(rho)
    G = _dp_drho(m, P)
    play = np.einsum("nij,nj->ni", G, rng.uniform(-U.play_mm, U.play_mm, (n, 3)))
    d = rng.standard_normal((n, 3))
    d *= (U.ball_mm * rng.uniform(0, 1, n) ** (1 / 3) / np.linalg.norm(d, axis=1))[:, None]
    F = np.array([0.0, 0.0, -U.payload_N])
    sag = np.einsum("nij,nkj,k->ni", G, G, F) / U.stiffness_N_per_mm
    thermal = np.einsum("nij,j->ni", J_bar, np.full(J_bar.shape[2], 1.0)) * (ALPHA_STEEL * m.L) * dT[:, None]
    return play + d + sag + thermal


def calibration_monte_carlo(m, n_machines=200, k=30, noise=0.005, check_grid=4, seed=0, U: Unmodelled | None = None):
    """Calibration over n_machines simulated machines (errors at the paper's tolerances, sigma = t/3): position
    measurements at k designed poses with `noise` (mm) plus the unmodelled effects U, the 60 raw errors
    identified (m.identify, no prior: the base parameters), the joint commands compensated by the calibrated
    inverse kinematics; the position error over a check grid of C_u after compensation, and the same machines
    with nothing unmodelled (the best case). Also: which orientation-causing parameters position measurements
    identify (m.identifiability), and how well the calibrated model predicts the orientation error."""
    U = U or Unmodelled()
    rng = np.random.default_rng(seed)
    tol = tolerances("raw", 3.0)
    design = m.design_calibration(m.calibration_grid(5), kind="position", k=k, criterion="D", sigma=noise)
    ident = m.identifiability(design)
    base = list(ident.base_parameters)
    pts = m.calibration_grid(check_grid)
    rho_nom = m.inverse_kinematics(pts)
    bars = [j for j, lab in enumerate(pkmsens.RAW_PARAMETERS) if lab[:-1] in ("dL1", "dL2")]
    Jb_meas = m.raw_jacobian(design.points)[:, :3, bars]
    Jb_chk = m.raw_jacobian(pts)[:, :3, bars]
    rms = lambda v: float(np.sqrt(np.mean(np.asarray(v) ** 2)))  # noqa: E731
    out = {k_: [] for k_ in ("before", "after_best", "after_real", "ori_before", "ori_after", "ori_pred_err")}
    est_err = {k_: [] for k_ in ORIENTATION_KINDS}
    for _ in range(n_machines):
        e = rng.standard_normal(60) * tol.sigma
        real = m.with_errors(e)
        p_true = real.forward_kinematics(design.rho)
        dT = np.linspace(0.0, U.drift_K * rng.uniform(0, 1), len(design.rho))
        fx = _effects(m, design.rho, design.points, U, rng, dT, Jb_meas)
        noise_v = rng.standard_normal(p_true.shape) * noise
        fits = {}
        for case, extra in (("best", 0.0), ("real", fx)):
            meas = pkmsens.Measurements.positions(design.rho, p_true + extra + noise_v, noise)
            fits[case] = m.identify(meas, parameters=base)  # the base parameters: the same fit, faster
        before = real.forward_kinematics(rho_nom) - pts
        out["before"].append(rms(np.linalg.norm(before, axis=1)))
        for case, fit in fits.items():
            rho_c = fit.machine.inverse_kinematics(pts)
            after = real.forward_kinematics(rho_c) - pts
            if case == "real":  # the same effects at use (another temperature, other play)
                dTu = np.full(len(pts), U.drift_K * rng.uniform(0, 1))
                after = after + _effects(m, rho_c, pts, U, rng, dTu, Jb_chk)
            out[f"after_{case}"].append(rms(np.linalg.norm(after, axis=1)))
        fit = fits["real"]
        _, th = real.pose(rho_nom)
        _, th_pred = fit.machine.pose(rho_nom)
        _, th_c = real.pose(fit.machine.inverse_kinematics(pts))
        out["ori_before"].append(rms(np.linalg.norm(th, axis=1)))
        out["ori_after"].append(rms(np.linalg.norm(th_c, axis=1)))
        out["ori_pred_err"].append(rms(np.linalg.norm(th_pred - th, axis=1)))
        for kind in ORIENTATION_KINDS:
            cols = [j for j, lab in enumerate(pkmsens.RAW_PARAMETERS) if lab[:-1] == kind]
            est_err[kind].append(fit.errors[cols] - e[cols])
    res = {k_: np.array(v) for k_, v in out.items()}
    sig = {kind: float(tol.sigma[pkmsens.RAW_PARAMETERS.index(kind + "1")]) for kind in ORIENTATION_KINDS}
    res["estimate_rms_over_sigma"] = {
        kind: float(np.sqrt(np.mean(np.square(est_err[kind]))) / sig[kind]) for kind in ORIENTATION_KINDS
    }
    mism = np.array(est_err["dL1"]) - np.array(est_err["dL2"])
    res["estimate_rms_over_sigma"]["dl = dL1 - dL2"] = float(np.sqrt(np.mean(mism**2)) / (np.sqrt(2) * sig["dL1"]))
    res.update(
        n_machines=n_machines,
        k=k,
        noise=noise,
        check_points=len(pts),
        unmodelled=U,
        base_parameters=tuple(ident.base_parameters),
        combinations=list(ident.combinations),
        rank=int(ident.rank),
        orientation_identifiable={
            kind: [lab for lab in ident.base_parameters if lab[:-1] == kind] for kind in ORIENTATION_KINDS
        },
    )
    return res
