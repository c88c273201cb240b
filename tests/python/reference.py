"""Independent plain-numpy/scipy reference implementation of the pkmsens mathematics (docs/math.md, Orthoglide).

This module re-derives, by hand and without the symbolic pipeline, every formula of
docs/math.md so that the pytest suite has a second, independent computation to
compare the C++ core with, and the benchmarks have a numpy baseline. It is written to be
read: each function follows one equation of docs/math.md / of the paper (Caro, Wenger, Bennis,
Chablat, *Sensitivity analysis of the Orthoglide*), and the comments say which.

Conventions (docs/math.md#machine-model): millimetres and radians; base frame R_b with origin O at the
intersection of the guide axes; leg frames R_i given by the matrices R_i (leg frame ->
base frame); e_1 = (1,0,0) and **e_2 = (0,0,1)** (the paper's e_2 is the z unit vector);
xi(1) = +1, xi(2) = -1 for the two bars of a parallelogram.

Array shapes. Every pose function accepts one pose p (shape (3,)) or a batch P (shape
(N, 3)) and returns the corresponding single or batched result (a leading axis N is
added for batches). The formulas are written once, vectorised over that batch axis and
over the leg axis (legs are always the axis right after the batch axis, of length 3);
``bench/numpy_baseline.py`` times these same functions on large batches.

Orderings (docs/math.md#linkage-method, #raw-errors, #closed-forms) are spelled out in the label tuples below
(RAW_PARAMETERS, POSITION_PARAMETERS, ORIENTATION_PARAMETERS, LINKAGE_PARAMETERS).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

# ---------------------------------------------------------------------------------------
# Machine data (docs/math.md#machine-model)
# ---------------------------------------------------------------------------------------

#: Default dimensions of the Orthoglide prototype (mm). a is not in the paper: docs/math.md#machine-model
#: takes the start of the stroke covering C_u, a = r + L + 73.21.
L0, D0, R0 = 310.58, 80.0, 31.0
A0 = R0 + L0 + 73.21  # 414.79


class Dims(NamedTuple):
    """Run-time dimensions (mm): bar length L, parallelogram width d, platform radius r,
    guide origin distance a."""

    L: float = L0
    d: float = D0
    r: float = R0
    a: float = A0


def as_dims(dims=None) -> Dims:
    """Dims from None (defaults), a Dims, a mapping with keys among L, d, r, a, or a
    4-sequence (L, d, r, a)."""
    if dims is None:
        return Dims()
    if isinstance(dims, Dims):
        return dims
    if isinstance(dims, dict):
        return Dims(**dims)
    return Dims(*dims)


#: R_i, the rotation matrices from leg frame R_i to base frame R_b; R_LEGS[i] is R_{i+1}.
R_LEGS = np.array(
    [
        [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        [[0, 0, -1], [1, 0, 0], [0, -1, 0]],
        [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
    ],
    dtype=float,
)
R_LEGS.setflags(write=False)

E1 = np.array([1.0, 0.0, 0.0])  # guide direction in the leg frame
E2 = np.array([0.0, 0.0, 1.0])  # small-side direction in the leg frame (paper's e_2 = z!)
XI = np.array([1.0, -1.0])  # xi(j), j = 1, 2

#: Base-frame guide directions u_i = R_i e_1 (rows: x, y, z for legs 1, 2, 3) and
#: small-side directions z_i = R_i e_2 (rows: z, -x, y).
U = R_LEGS @ E1
Z = R_LEGS @ E2

#: Workspace C_u and its named points (docs/math.md#machine-model).
CUBE_LO, CUBE_HI = -73.21, 126.79
Q1 = np.full(3, CUBE_LO)
O = np.zeros(3)
Q2 = np.full(3, CUBE_HI)


def a0_vec(a):
    """Nominal A_i in the leg frame: a0 = (-a, 0, 0)."""
    return np.array([-a, 0.0, 0.0])


def c0_vec(r):
    """Nominal C_i relative to P in the leg frame: c0 = (-r, 0, 0)."""
    return np.array([-r, 0.0, 0.0])


# ---------------------------------------------------------------------------------------
# Labels and orderings
# ---------------------------------------------------------------------------------------

#: Raw errors of one leg, docs/math.md#raw-errors order (20 per leg).
RAW_LEG = (
    "dax",
    "day",
    "daz",
    "drho",
    "dthAx",
    "dthAy",
    "dthAz",
    "db",
    "dthBx",
    "dthBy",
    "dthBz",
    "dL1",
    "dL2",
    "dc",
    "dthCx",
    "dthCy",
    "dthCz",
    "dCx",
    "dCy",
    "dCz",
)
#: Paper's position parameters of one leg, docs/math.md#closed-forms order (11 per leg).
POSITION_LEG = ("dL", "dex", "dey", "dez", "dthAx", "dthAy", "dthAz", "dl", "dm", "dgx", "dgy")
#: Paper's orientation parameters of one leg, docs/math.md#closed-forms order (6 per leg).
ORIENTATION_LEG = ("dl", "dm", "dthAx", "dthAy", "dgx", "dgy")
#: Linkage design parameters of one leg, docs/math.md#linkage-method order.
LINKAGE_LEG = ("a", "h", "k", "rho", "L", "r")


def _per_leg(names):
    return tuple(f"{name}{i}" for i in (1, 2, 3) for name in names)


RAW_PARAMETERS = _per_leg(RAW_LEG)  # 60: 'dax1' ... 'dL11', 'dL21' ... 'dCz3'
POSITION_PARAMETERS = _per_leg(POSITION_LEG)  # 33
ORIENTATION_PARAMETERS = _per_leg(ORIENTATION_LEG)  # 18
LINKAGE_PARAMETERS = _per_leg(LINKAGE_LEG)  # 18: a1 h1 k1 rho1 L1 r1 a2 ...

#: True for the raw errors that are angles (rad), False for lengths (mm).
RAW_IS_ANGLE = np.array([name.startswith("dth") for name in RAW_PARAMETERS])

# Linear maps from the 20 raw errors of a leg to the paper's combined parameters (docs/math.md#closed-forms):
#   de = da + drho e_1 - dC,  dgamma = dthB - dthC,  dm = db - dc,
#   dl = dL1 - dL2,  dL = (dL1 + dL2)/2.
_COMBINATIONS = {
    "dL": {"dL1": 0.5, "dL2": 0.5},
    "dex": {"dax": 1, "drho": 1, "dCx": -1},
    "dey": {"day": 1, "dCy": -1},
    "dez": {"daz": 1, "dCz": -1},
    "dthAx": {"dthAx": 1},
    "dthAy": {"dthAy": 1},
    "dthAz": {"dthAz": 1},
    "dl": {"dL1": 1, "dL2": -1},
    "dm": {"db": 1, "dc": -1},
    "dgx": {"dthBx": 1, "dthCx": -1},
    "dgy": {"dthBy": 1, "dthCy": -1},
}


def _leg_map(names):
    block = np.zeros((len(names), len(RAW_LEG)))
    for row, name in enumerate(names):
        for raw, coef in _COMBINATIONS[name].items():
            block[row, RAW_LEG.index(raw)] = coef
    return np.kron(np.eye(3), block)  # legs are independent: block diagonal


#: eps_q = M33 e (33x60) and eps_theta = M18 e (18x60), e the 60 raw errors.
M33 = _leg_map(POSITION_LEG)
M18 = _leg_map(ORIENTATION_LEG)
M33.setflags(write=False)
M18.setflags(write=False)

# Selection matrices putting the paper's 21 J_pp parameters (per leg dL, de, dthA) and 18
# J_tt parameters into the 33 of J: eps_p = S_PP eps_q, eps_theta = S_PT eps_q, hence
# J = J_pp S_PP + J_pt S_PT (the dthAx, dthAy columns get both contributions).
_PP_LEG = ("dL", "dex", "dey", "dez", "dthAx", "dthAy", "dthAz")
S_PP = np.kron(np.eye(3), np.array([[1.0 if a == b else 0.0 for b in POSITION_LEG] for a in _PP_LEG]))
S_PT = np.kron(np.eye(3), np.array([[1.0 if a == b else 0.0 for b in POSITION_LEG] for a in ORIENTATION_LEG]))


# ---------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------


def _batch(p):
    """(N, 3) float array from a pose or a batch of poses, and whether it was a single pose."""
    P = np.asarray(p, dtype=float)
    if P.shape[-1:] != (3,) or P.ndim not in (1, 2):
        raise ValueError(f"expected a point of shape (3,) or a batch of shape (N, 3), got {P.shape}")
    return np.atleast_2d(P), P.ndim == 1


def _unbatch(x, single):
    return x[0] if single else x


def rot(v):
    """Rot(v): exponential map of a rotation vector (base of the exact model, docs/math.md#exact-model)."""
    return Rotation.from_rotvec(np.asarray(v, dtype=float)).as_matrix()


# ---------------------------------------------------------------------------------------
# Kinematics (docs/math.md#machine-model)
# ---------------------------------------------------------------------------------------


def inverse_kinematics(p, L=L0, r=R0, a=A0):
    """rho_i = a + q_x - r - sqrt(L^2 - q_y^2 - q_z^2), q = R_i^T P (slider behind C_i).

    Raises ValueError when a leg cannot reach the pose (L^2 <= q_y^2 + q_z^2)."""
    P, single = _batch(p)
    q = np.einsum("lji,nj->nli", R_LEGS, P)  # q[n, i] = R_i^T P_n (leg frame)
    s = L**2 - q[..., 1] ** 2 - q[..., 2] ** 2  # squared projection of the bar on u_i
    if not np.all(s > 0):
        raise ValueError("unreachable pose: L^2 <= q_y^2 + q_z^2 for some leg")
    rho = a + q[..., 0] - r - np.sqrt(s)
    return _unbatch(rho, single)


def forward_kinematics(rho, L=L0, r=R0, a=A0):
    """P from the joint coordinates: intersection of the spheres |P - S_i| = L,
    S_i = A_i + rho_i u_i - R_i c0, on the branch with w_i . u_i > 0 for every leg.

    Trilateration: the two intersection points are the circumcentre of S_1 S_2 S_3 plus or
    minus h along the normal of their plane, h^2 = L^2 - (circumradius)^2."""
    rho_b, single = _batch(rho)
    S = np.einsum("lij,j->li", R_LEGS, a0_vec(a) - c0_vec(r))[None] + rho_b[..., None] * U[None]  # (N, leg, xyz)
    ea, eb = S[:, 0] - S[:, 2], S[:, 1] - S[:, 2]
    axb = np.cross(ea, eb)
    axb2 = np.sum(axb**2, axis=-1, keepdims=True)
    centre = S[:, 2] + np.cross(np.sum(ea**2, -1, keepdims=True) * eb - np.sum(eb**2, -1, keepdims=True) * ea, axb) / (
        2 * axb2
    )
    h2 = L**2 - np.sum((centre - S[:, 0]) ** 2, axis=-1)
    if not np.all(h2 >= 0):
        raise ValueError("no assembly: the three spheres do not intersect")
    normal = axb / np.sqrt(axb2)
    cands = centre[:, None, :] + np.array([1.0, -1.0])[None, :, None] * (
        np.sqrt(h2)[:, None, None] * normal[:, None, :]
    )
    # w_i . u_i for both candidates; keep the one where the smallest is the largest (> 0).
    wu = np.einsum("nckx,kx->nck", cands[:, :, None, :] - S[:, None], U) / L
    best = np.argmax(wu.min(axis=-1), axis=1)
    if not np.all(wu[np.arange(len(best)), best].min(axis=-1) > 0):
        raise ValueError("no assembly with w_i . u_i > 0 on every leg")
    return _unbatch(cands[np.arange(len(best)), best], single)


def bar_directions(p, L=L0, r=R0, a=A0):
    """w_i = (C_i - B_i)/L (unit bar directions), shape (3, 3) [leg, xyz] or (N, 3, 3),
    together with rho (3,) or (N, 3)."""
    P, single = _batch(p)
    rho = inverse_kinematics(P, L, r, a)
    A = R_LEGS @ a0_vec(a)  # A_i = R_i a0
    B = A[None] + rho[..., None] * U[None]  # B_i = A_i + rho_i u_i
    C = P[:, None, :] + (R_LEGS @ c0_vec(r))[None]  # C_i = P + R_i c0
    w = (C - B) / L
    return _unbatch(w, single), _unbatch(rho, single)


def velocity_transmission_factors(p, L=L0, r=R0, a=A0):
    """Singular values (descending) of dP/drho.

    From rho_dot_i = (w_i . P_dot)/(w_i . u_i): drho/dP = diag(1/(w_i.u_i)) F with F the
    matrix of rows w_i^T, so dP/drho = F^{-1} diag(w_i . u_i)."""
    P, single = _batch(p)
    w, _ = bar_directions(P, L, r, a)
    wu = np.einsum("nkx,kx->nk", w, U)
    dP_drho = np.linalg.solve(w, np.eye(3)[None] * wu[:, None, :])  # F^{-1} diag(w.u)
    return _unbatch(np.linalg.svd(dP_drho, compute_uv=False), single)


# ---------------------------------------------------------------------------------------
# Linkage kinematic analysis (docs/math.md#linkage-method, paper section 3.1)
# ---------------------------------------------------------------------------------------


def linkage_C(p, L=L0, r=R0, a=A0):
    """Sensitivity matrix C = -A^{-1} B (3x18, or Nx3x18) of the linkage method.

    Written from the paper's implicit functions (h_i = k_i = 0 nominally, a_i = a,
    L_i = L, r_i = r):
        F_1 = (-r_1 + p_x + a_1 - rho_1)^2 + (p_y - h_1)^2 + (p_z - k_1)^2 - L_1^2
        F_2 = (p_x - h_2)^2 + (-r_2 + p_y + a_2 - rho_2)^2 + (p_z - k_2)^2 - L_2^2
        F_3 = (p_x - h_3)^2 + (p_y - k_3)^2 + (-r_3 + p_z + a_3 - rho_3)^2 - L_3^2
    with the partial derivatives taken by hand. Columns leg by leg (a, h, k, rho, L, r).
    """
    P, single = _batch(p)
    rho = inverse_kinematics(P, L, r, a)
    px, py, pz = P.T
    # The "long" component of C_i - B_i, along the guide of leg i:
    X1 = -r + px + a - rho[:, 0]
    Y2 = -r + py + a - rho[:, 1]
    Z3 = -r + pz + a - rho[:, 2]
    n = len(P)
    A = np.empty((n, 3, 3))
    B = np.zeros((n, 3, 18))
    # A_i = dF_i/dp
    A[:, 0] = 2 * np.stack([X1, py, pz], -1)
    A[:, 1] = 2 * np.stack([px, Y2, pz], -1)
    A[:, 2] = 2 * np.stack([px, py, Z3], -1)
    # B_i = dF_i/d(a_i, h_i, k_i, rho_i, L_i, r_i)
    #   the long component X enters as +a, -rho, -r; h and k enter as (p - h), (p - k).
    B[:, 0, 0:6] = 2 * np.stack([X1, -py, -pz, -X1, -np.full(n, L), -X1], -1)
    B[:, 1, 6:12] = 2 * np.stack([Y2, -px, -pz, -Y2, -np.full(n, L), -Y2], -1)
    B[:, 2, 12:18] = 2 * np.stack([Z3, -px, -py, -Z3, -np.full(n, L), -Z3], -1)
    C = -np.linalg.inv(A) @ B  # A is the (nonsingular over C_u) parallel Jacobian
    return _unbatch(C, single)


# ---------------------------------------------------------------------------------------
# Differential vector method: closed forms (docs/math.md#closed-forms, paper section 3.2)
# ---------------------------------------------------------------------------------------


class DVM(NamedTuple):
    """All the matrices of the differential vector method at one pose (or a batch)."""

    rho: np.ndarray  # (3,)     joint coordinates
    w: np.ndarray  # (3, 3)   rows w_i
    n: np.ndarray  # (3, 3)   rows n_i = R_i e_2 x w_i
    D: np.ndarray  # (3, 3)
    E: np.ndarray  # (3, 24)  per leg (dl, dm, dthA xyz, dgamma xyz)
    J_tt_full: np.ndarray  # (3, 24)  D^{-1} E
    J_tt: np.ndarray  # (3, 18)  dthAz, dgz columns dropped
    F: np.ndarray  # (3, 3)   rows w_i
    G: np.ndarray  # (3, 21)  per leg (dL, de xyz, dthA xyz)
    H: np.ndarray  # (3, 3)   rows -(R_i c0 x w_i)
    J_pp: np.ndarray  # (3, 21)
    J_pt: np.ndarray  # (3, 18)
    J: np.ndarray  # (3, 33)
    J_raw: np.ndarray  # (3, 60)  J M33
    J_theta_raw: np.ndarray  # (3, 60)  J_tt M18


#: Columns of E (8 per leg) kept in J_tt: all but dthAz (4) and dgz (7).
_KEEP_TT = np.array([8 * i + k for i in range(3) for k in (0, 1, 2, 3, 5, 6)])


def dvm(p, L=L0, d=D0, r=R0, a=A0) -> DVM:
    """Every closed form of docs/math.md#closed-forms at p (shapes of DVM, with a leading N for batches)."""
    P, single = _batch(p)
    N = len(P)
    w, rho = bar_directions(P, L, r, a)  # (N, leg, xyz)
    Zb = np.broadcast_to(Z, w.shape)
    Ub = np.broadcast_to(U, w.shape)
    n = np.cross(Zb, w)  # n_i = R_i e_2 x w_i

    # --- orientation: d n_i^T dtheta = dl + dm w_i^T R_i e_2 + d n_i^T R_i (dthA + dgamma)
    D = d * n
    nR = np.einsum("nlx,lxj->nlj", n, R_LEGS)  # n_i^T R_i (row, leg frame)
    wz = np.einsum("nlx,lx->nl", w, Z)  # w_i^T R_i e_2
    E_leg = np.concatenate([np.ones((N, 3, 1)), wz[..., None], d * nR, d * nR], axis=-1)  # (N, 3, 8)
    E = _block_rows(E_leg)  # (N, 3, 24)
    # D and F are 3x3 and well conditioned over C_u: a batched explicit inverse then a
    # batched product is 2-3x faster in numpy than np.linalg.solve, to the same digits.
    J_tt_full = np.linalg.inv(D) @ E
    J_tt = J_tt_full[..., _KEEP_TT]

    # --- position: w_i^T dp = dL + w_i^T R_i de + rho_i (u_i x w_i)^T R_i dthA - (R_i c0 x w_i)^T dtheta
    F = w
    wR = np.einsum("nlx,lxj->nlj", w, R_LEGS)  # w_i^T R_i
    uxw = np.cross(Ub, w)  # R_i e_1 x w_i
    uxwR = np.einsum("nlx,lxj->nlj", uxw, R_LEGS)
    G_leg = np.concatenate([np.ones((N, 3, 1)), wR, rho[..., None] * uxwR], axis=-1)  # (N, 3, 7)
    G = _block_rows(G_leg)  # (N, 3, 21)
    Rc0 = np.broadcast_to(R_LEGS @ c0_vec(r), w.shape)  # R_i c0 (base frame)
    H = -np.cross(Rc0, w)
    F_inv = np.linalg.inv(F)
    J_pp = F_inv @ G
    J_pt = F_inv @ (H @ J_tt)
    J = _rmul(J_pp, S_PP) + _rmul(J_pt, S_PT)
    out = DVM(rho, w, n, D, E, J_tt_full, J_tt, F, G, H, J_pp, J_pt, J, _rmul(J, M33), _rmul(J_tt, M18))
    return DVM(*(_unbatch(x, single) for x in out))


def _rmul(X, M):
    """X @ M for a stack X (..., k) and a constant M (k, m), as one BLAS product."""
    return (X.reshape(-1, X.shape[-1]) @ M).reshape(X.shape[:-1] + (M.shape[1],))


def _block_rows(blocks):
    """(N, 3, k) per-leg rows -> (N, 3, 3k): row i holds leg i's block in columns k i .. k i + k."""
    N, legs, k = blocks.shape
    out = np.zeros((N, legs, legs * k))
    for i in range(legs):  # loop over the 3 legs only
        out[:, i, k * i : k * (i + 1)] = blocks[:, i]
    return out


# Thin accessors with the names of docs/math.md (all take p of shape (3,) or (N, 3)).
def w(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).w


def n(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).n


def D(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).D


def E(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).E


def J_tt(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).J_tt


def F(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).F


def G(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).G


def H(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).H


def J_pp(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).J_pp


def J_pt(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).J_pt


def J(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).J


def J_raw(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).J_raw


def J_theta_raw(p, L=L0, d=D0, r=R0, a=A0):
    return dvm(p, L, d, r, a).J_theta_raw


# ---------------------------------------------------------------------------------------
# Sensitivity indices (docs/math.md#sensitivity-indices)
# ---------------------------------------------------------------------------------------


def mu(p, L=L0, d=D0, r=R0, a=A0):
    """mu_k = sqrt(sum_i sum_m J[m, 11 i + k]^2), k = 0..10 (11,) or (N, 11)."""
    Jq = J(p, L, d, r, a)
    Jq = Jq.reshape(Jq.shape[:-1] + (3, 11))  # [..., m, leg, k]
    return np.sqrt(np.sum(Jq**2, axis=(-3, -2)))


def nu_components(p, L=L0, d=D0, r=R0, a=A0):
    """(nu_x, nu_y, nu_z) for r = 0..5: shape (3, 6) or (N, 3, 6);
    nu_{m r} = sqrt(sum_j J_tt[m, 6 j + r]^2)."""
    Jt = J_tt(p, L, d, r, a)
    Jt = Jt.reshape(Jt.shape[:-1] + (3, 6))  # [..., m, leg, r]
    return np.sqrt(np.sum(Jt**2, axis=-2))


def Q_matrix(nx, ny, nz):
    """The paper's Q_r = Rz(nz) Ry(ny) Rx(nx), written out as printed (last axes 3x3)."""
    cx, sx, cy, sy, cz, sz = np.cos(nx), np.sin(nx), np.cos(ny), np.sin(ny), np.cos(nz), np.sin(nz)
    return np.stack(
        [
            np.stack([cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx], -1),
            np.stack([sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx], -1),
            np.stack([-sy, cy * sx, cy * cx], -1),
        ],
        -2,
    )


def nu(p, L=L0, d=D0, r=R0, a=A0):
    """nu_r = arccos((tr Q_r - 1)/2), r = 0..5 (6,) or (N, 6): the rotation angle of Q_r."""
    c = nu_components(p, L, d, r, a)
    Q = Q_matrix(c[..., 0, :], c[..., 1, :], c[..., 2, :])
    tr = np.trace(Q, axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))


def nu_small_angle(p, L=L0, d=D0, r=R0, a=A0):
    """Small-angle index sqrt(nu_x^2 + nu_y^2 + nu_z^2), (6,) or (N, 6)."""
    c = nu_components(p, L, d, r, a)
    return np.sqrt(np.sum(c**2, axis=-2))


# ---------------------------------------------------------------------------------------
# Exact perturbed model (docs/math.md#exact-model)
# ---------------------------------------------------------------------------------------


def _split_raw(errors60):
    """The 60 raw errors as a dict of per-leg arrays (leg axis first)."""
    e = np.asarray(errors60, dtype=float)
    if e.shape != (60,):
        raise ValueError(f"expected 60 raw errors, got shape {e.shape}")
    e = e.reshape(3, 20)
    return {
        "da": e[:, 0:3],
        "drho": e[:, 3],
        "dthA": e[:, 4:7],
        "db": e[:, 7],
        "dthB": e[:, 8:11],
        "dL": e[:, 11:13],
        "dc": e[:, 13],
        "dthC": e[:, 14:17],
        "dC": e[:, 17:20],
    }


def bar_base_points(rho, errors60, dims=None):
    """B_ij (3 legs, 2 bars, xyz) in the base frame, with Ra_i = R_i Rot(dthA_i):
    A_i  = R_i (a0 + da_i)
    B_i  = A_i + Ra_i (rho_i + drho_i) e_1
    B_ij = B_i + Ra_i xi(j) (d + db_i)/2 Rot(dthB_i) e_2"""
    dm = as_dims(dims)
    e = _split_raw(errors60)
    rho = np.asarray(rho, dtype=float)
    out = np.empty((3, 2, 3))
    for i in range(3):
        Ra = R_LEGS[i] @ rot(e["dthA"][i])
        Ai = R_LEGS[i] @ (a0_vec(dm.a) + e["da"][i])
        Bi = Ai + Ra @ ((rho[i] + e["drho"][i]) * E1)
        side = Ra @ rot(e["dthB"][i]) @ E2 * (dm.d + e["db"][i]) / 2
        out[i] = Bi + XI[:, None] * side
    return out


def bar_platform_points(errors60, dims=None):
    """C_ij - P in the platform frame (3, 2, 3), so that C_ij = P + Rp @ value:
    C_i  = P + Rp R_i (c0 + dC_i)
    C_ij = C_i + Rp R_i xi(j) (d + dc_i)/2 Rot(dthC_i) e_2"""
    dm = as_dims(dims)
    e = _split_raw(errors60)
    out = np.empty((3, 2, 3))
    for i in range(3):
        Ci = R_LEGS[i] @ (c0_vec(dm.r) + e["dC"][i])
        side = R_LEGS[i] @ rot(e["dthC"][i]) @ E2 * (dm.d + e["dc"][i]) / 2
        out[i] = Ci + XI[:, None] * side
    return out


def _bar_lengths(errors60, dims):
    return as_dims(dims).L + _split_raw(errors60)["dL"]  # (3, 2): L + dL_ij


def residual(P, Rp, rho, errors60, dims=None):
    """The 6 bar residuals g_ij = |C_ij - B_ij| - (L + dL_ij), order leg 1 bar 1, leg 1
    bar 2, leg 2 bar 1, ... P: (3,) platform point, Rp: (3, 3) platform rotation matrix,
    rho: (3,) joint inputs, errors60: raw errors in docs/math.md#raw-errors order."""
    Bij = bar_base_points(rho, errors60, dims)
    Cij = np.asarray(P, float) + bar_platform_points(errors60, dims) @ np.asarray(Rp, float).T
    return (np.linalg.norm(Cij - Bij, axis=-1) - _bar_lengths(errors60, dims)).ravel()


def pose_error(p, errors60, dims=None, tol=1e-10):
    """Exact pose error of the perturbed machine whose joints are driven to the nominal
    inverse kinematics of the target p: (dp, theta) with dp = P - p and theta the rotation
    vector of the platform (Rp = Rot(theta)).

    Solved by scipy's Levenberg-Marquardt (MINPACK) on the 6 unknowns (dp, theta) from
    (0, 0), with the tightest tolerances; the error points and rotations that do not
    depend on the unknowns are built once. Raises RuntimeError if the residual stays above
    tol (mm)."""
    dm = as_dims(dims)
    p = np.asarray(p, dtype=float)
    rho = inverse_kinematics(p, dm.L, dm.r, dm.a)
    Bij = bar_base_points(rho, errors60, dm)
    Cp = bar_platform_points(errors60, dm)
    lengths = _bar_lengths(errors60, dm)

    def fun(x):
        Cij = (p + x[:3]) + Cp @ rot(x[3:]).T
        return (np.linalg.norm(Cij - Bij, axis=-1) - lengths).ravel()

    sol = least_squares(fun, np.zeros(6), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if not np.max(np.abs(sol.fun)) <= tol:
        raise RuntimeError(f"exact model did not converge at p={p}: max residual {np.max(np.abs(sol.fun)):.3g}")
    return sol.x[:3].copy(), sol.x[3:].copy()
