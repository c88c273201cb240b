"""pkmsens.compare: the equal footing and every compared quantity against independent computations
(the homogeneity of the kinematics, finite differences of the exact model, brute force over the
vertices of the tolerance box, closed forms for one error, a cost recomputed from the allocated
tolerances)."""

import itertools
import math
import pathlib

import numpy as np
import pytest

import pkmsens
from pkmsens import _compare

S = 1.7  # the scale of the similar machine
MU_ANGLE = np.array([s.startswith(("dth", "dg")) for s in pkmsens.MU_LABELS])
NU_ANGLE = np.array([s.startswith(("dth", "dg")) for s in pkmsens.NU_LABELS])
RAW = list(pkmsens.RAW_PARAMETERS)
IS_ANGLE = np.array([s.startswith("dth") for s in RAW])


def similar(m, s):
    """The machine of the same class with every dimension multiplied by s (public API only)."""
    return type(m)(**{k: s * val for k, val in m.dimensions.items()})


def box_grid(lo, hi, n):
    axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
    return np.array(list(itertools.product(*axes)))


def cylinder_grid(center, radius, z0, z1, n):
    pts = [tuple(center)]
    for j in range(1, n):
        for q in range(6 * j):
            phi = 2 * math.pi * q / (6 * j)
            pts.append(
                (center[0] + radius * j / (n - 1) * math.cos(phi), center[1] + radius * j / (n - 1) * math.sin(phi))
            )
    return np.array([(x, y, z) for z in np.linspace(z0, z1, n) for (x, y) in pts])


def fd_jacobian(m, p, h=1e-6):
    """(6, 60) by central differences of the exact pose error (Newton on the closure)."""
    J = np.zeros((6, 60))
    for k in range(60):
        e = np.zeros(60)
        e[k] = h
        dp1, th1 = m.pose_error(p, e)
        dp0, th0 = m.pose_error(p, -e)
        J[:3, k] = (dp1 - dp0) / (2 * h)
        J[3:, k] = (th1 - th0) / (2 * h)
    return J


def test_kinematics_are_homogeneous_of_degree_one():
    # The law the footing rests on: at s p, the similar machine has the same mu of length errors,
    # s times those of angle errors; nu of lengths 1/s times, of angles the same; the same VTF.
    m = pkmsens.Orthoglide()
    ms = similar(m, S)
    P = m.workspace_grid(3)
    mu, mus = m.mu(P), ms.mu(S * P)
    np.testing.assert_allclose(mus[:, ~MU_ANGLE], mu[:, ~MU_ANGLE], rtol=1e-10)
    np.testing.assert_allclose(mus[:, MU_ANGLE], S * mu[:, MU_ANGLE], rtol=1e-10)
    # (nu itself is the angle of a finite rotation of nu_x, nu_y, nu_z radians, docs/math.md:
    # degree 0 for angle errors; its small-angle form is the homogeneous one for length errors.)
    nu, nus = m.nu_small_angle(P), ms.nu_small_angle(S * P)
    np.testing.assert_allclose(nus[:, ~NU_ANGLE], nu[:, ~NU_ANGLE] / S, rtol=1e-10)
    np.testing.assert_allclose(nus[:, NU_ANGLE], nu[:, NU_ANGLE], rtol=1e-10)
    np.testing.assert_allclose(ms.nu(S * P)[:, NU_ANGLE], m.nu(P)[:, NU_ANGLE], rtol=1e-10)
    np.testing.assert_allclose(ms.velocity_transmission_factors(S * P), m.velocity_transmission_factors(P), rtol=1e-10)


@pytest.mark.parametrize("make", [pkmsens.Orthoglide, pkmsens.LinearDelta])
def test_scaled_machine_statistics_against_the_similar_machine(make):
    # compare at workspace scale 200 s: its numbers are those of the similar machine (built here
    # through the public constructor) over s times the declared grid (built here), and follow
    # the homogeneity law against the comparison at the machine's own volume.
    m = make()
    ws = m.workspace_info
    lo, hi = np.array(ws["lo"]), np.array(ws["hi"])
    if ws["type"] == "box":
        side = float(np.prod(hi - lo)) ** (1 / 3)
        grid = box_grid(lo, hi, 3)
    else:
        side = (math.pi * ws["radius"] ** 2 * (hi[2] - lo[2])) ** (1 / 3)
        grid = cylinder_grid(0.5 * (lo[:2] + hi[:2]), ws["radius"], lo[2], hi[2], 3)
    c1 = pkmsens.compare([m], workspace_scale=side, grid=3, synthesis=False)
    cs = pkmsens.compare([m], workspace_scale=S * side, grid=3, synthesis=False)
    np.testing.assert_allclose(c1.scale, [1.0], rtol=1e-12)
    np.testing.assert_allclose(cs.scale, [S], rtol=1e-12)
    ms = similar(m, S)
    mu = ms.mu(S * grid)
    np.testing.assert_allclose(cs.mu_mean[0], mu.mean(axis=0), rtol=1e-10)
    np.testing.assert_allclose(cs.mu_max[0], mu.max(axis=0), rtol=1e-10)
    np.testing.assert_allclose(cs.nu_mean[0], ms.nu(S * grid).mean(axis=0), rtol=1e-10)
    np.testing.assert_allclose(cs.mu_mean[0, MU_ANGLE], S * c1.mu_mean[0, MU_ANGLE], rtol=1e-10)
    np.testing.assert_allclose(cs.mu_mean[0, ~MU_ANGLE], c1.mu_mean[0, ~MU_ANGLE], rtol=1e-10)
    np.testing.assert_allclose(cs.nu_max[0, NU_ANGLE], c1.nu_max[0, NU_ANGLE], rtol=1e-10)
    np.testing.assert_allclose(cs.nu_max[0, ~NU_ANGLE], c1.nu_max[0, ~NU_ANGLE] / S, rtol=1e-2)
    np.testing.assert_allclose(cs.volume, [(S * side) ** 3], rtol=1e-10)
    assert cs.machines[0].dimensions == pytest.approx({k: S * x for k, x in m.dimensions.items()}, rel=1e-12)
    assert cs.machines[0].contains(S * grid).all()


def test_worst_case_probability_and_gap_follow_the_scaling_of_the_tolerances():
    # For the similar machine, position errors with tolerances (t_len, t_ang) are s times those of
    # the machine with (t_len / s, t_ang), orientation errors the same: exactly, on the exact
    # model too (the closure is homogeneous), so the relative model gap is the same.
    m = pkmsens.LinearDelta()
    a = math.radians(0.03)
    req = {"position": 0.3, "orientation": math.radians(0.25), "probability": 0.99}
    cs = pkmsens.compare([m], S * 200, pkmsens.Tolerances(length=0.05, angle=a), grid=3, synthesis=False)
    c1 = pkmsens.compare(
        [m],
        200,
        pkmsens.Tolerances(length=0.05 / S, angle=a),
        grid=3,
        synthesis=False,
        requirement={**req, "position": 0.3 / S},
    )
    np.testing.assert_allclose(cs.worst_case_position_max, S * c1.worst_case_position_max, rtol=1e-9)
    np.testing.assert_allclose(cs.worst_case_position_mean, S * c1.worst_case_position_mean, rtol=1e-9)
    np.testing.assert_allclose(cs.worst_case_orientation_max, c1.worst_case_orientation_max, rtol=1e-9)
    # (worst_pose: the linear Delta's mirror symmetry makes it a tie, so it is not compared)
    np.testing.assert_allclose(cs.probability_position_min, c1.probability_position_min, rtol=1e-7)
    np.testing.assert_allclose(cs.probability_orientation_min, c1.probability_orientation_min, rtol=1e-7)
    np.testing.assert_allclose(cs.gap_position_max, c1.gap_position_max, rtol=1e-8)
    np.testing.assert_allclose(cs.gap_orientation_mean, c1.gap_orientation_mean, rtol=1e-8)


def test_worst_case_by_brute_force_over_the_vertices_and_the_gap_by_own_draws():
    # Ten nonzero tolerances, the 8 corners of the cube: the worst case is the largest |J e| over
    # the 2^10 vertices, J by finite differences of the exact model. The gap: draws of our own
    # through the exact model and through that J, relative RMS of the difference (statistical
    # agreement: other draws than the library's).
    m = pkmsens.Orthoglide()
    t = np.zeros(60)
    picked = ["drho1", "dthAy1", "dthAz2", "dL11", "dax3", "dthCx2", "dc1", "dCz3", "dthBy1", "day2"]
    idx = [RAW.index(s) for s in picked]
    t[idx] = np.where(IS_ANGLE[idx], math.radians(0.3), 0.5)
    tol = pkmsens.Tolerances(values=t)
    c = pkmsens.compare([m], None, tol, grid=2, synthesis=False, gap_samples=3000)
    lo, hi = m.workspace
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(idx))))
    E = np.zeros((len(signs), 60))
    E[:, idx] = signs * t[idx]
    rng = np.random.default_rng(7)
    best_p, best_o, gaps = [], [], []
    for p in box_grid(lo, hi, 2):
        J = fd_jacobian(m, p)
        best_p.append(np.linalg.norm(E @ J[:3].T, axis=1).max())
        best_o.append(np.linalg.norm(E @ J[3:].T, axis=1).max())
        D = rng.standard_normal((3000, 60)) * (t / 3)
        exact, _ = m.pose_error(np.repeat(p[None], len(D), axis=0), D)
        lin = D @ J[:3].T
        gaps.append(np.sqrt(np.mean(np.sum((exact - lin) ** 2, axis=1)) / np.mean(np.sum(lin**2, axis=1))))
    np.testing.assert_allclose(c.worst_case_position_max, [max(best_p)], rtol=1e-6)
    np.testing.assert_allclose(c.worst_case_position_mean, [np.mean(best_p)], rtol=1e-6)
    np.testing.assert_allclose(c.worst_case_orientation_max, [max(best_o)], rtol=1e-6)
    np.testing.assert_allclose(c.gap_position_mean, [np.mean(gaps)], rtol=0.06)
    assert 1e-4 < c.gap_position_max[0] < 0.1
    # The gap is a second-order effect: doubling the tolerances about doubles it.
    c2 = pkmsens.compare([m], None, pkmsens.Tolerances(values=2 * t), grid=2, synthesis=False, gap_samples=3000)
    assert 1.8 < c2.gap_position_mean[0] / c.gap_position_mean[0] < 2.2


def test_probability_and_contributions_of_one_error_in_closed_form():
    # One normal error e ~ N(0, sigma^2) on drho1: |dp| = |J_k| |e|, so P(|dp| <= eps) =
    # erf(eps / (sqrt(2) sigma |J_k|)); it is the only contribution.
    m = pkmsens.Orthoglide()
    k = RAW.index("drho1")
    t = np.zeros(60)
    t[k] = 0.5
    tol = pkmsens.Tolerances(values=t)
    eps = 0.2
    c = pkmsens.compare([m], None, tol, grid=2, synthesis=False, requirement={"position": eps, "orientation": None})
    lo, hi = m.workspace
    ps = []
    for p in box_grid(lo, hi, 2):
        jk = np.linalg.norm(fd_jacobian(m, p)[:3, k])
        ps.append(math.erf(eps / (math.sqrt(2) * (t[k] / 3) * jk)))
    np.testing.assert_allclose(c.probability_position_min, [min(ps)], rtol=1e-6)
    np.testing.assert_allclose(c.probability_position_mean, [np.mean(ps)], rtol=1e-6)
    assert np.isnan(c.probability_orientation_min[0])
    j = c.types.index("drho")
    assert c.shares_position[0, j] == pytest.approx(1.0)
    assert c.dominant_position[0][0] == ("drho", pytest.approx(1.0))
    assert c.angle_share_position[0] == 0.0
    # Angle errors only: every share of the position variance comes from angles.
    ta = np.where(IS_ANGLE, math.radians(0.03), 0.0)
    ca = pkmsens.compare([m], None, pkmsens.Tolerances(values=ta), grid=2, synthesis=False)
    assert ca.angle_share_position[0] == pytest.approx(1.0)
    np.testing.assert_allclose(ca.shares_position.sum(axis=1), [1.0], rtol=1e-12)


def test_vtf_footing_finds_the_declared_cube_of_the_orthoglide_and_is_scale_free():
    # The Orthoglide's cube C_u is, by design, where the VTF stay within [1/2, 2]: asking for the
    # smallest VTF of the cube's grid gives back the cube itself (factor 1).
    m = pkmsens.Orthoglide()
    lo, hi = m.workspace
    target = float(m.velocity_transmission_factors(box_grid(lo, hi, 3)).min())
    c = pkmsens.compare([m], None, footing="vtf", vtf=target, grid=3, synthesis=False)
    np.testing.assert_allclose(c.region_factor, [1.0], rtol=1e-9)
    # A linear Delta at vtf 0.5: its resized cylinder (checked on a grid built here) has smallest
    # VTF 0.5, and the machine scaled to a 200 mm cube's volume has the same VTF over it.
    d = pkmsens.LinearDelta()
    cd = pkmsens.compare([d], None, footing="vtf", grid=3, synthesis=False)
    ws = cd.workspaces[0]
    g = cylinder_grid(0.5 * (np.array(ws["lo"][:2]) + ws["hi"][:2]), ws["radius"], ws["lo"][2], ws["hi"][2], 3)
    assert d.velocity_transmission_factors(g).min() == pytest.approx(0.5, rel=1e-9)
    assert cd.region_factor[0] < 1.0  # the declared cylinder goes below 0.5
    c2 = pkmsens.compare([d], 200.0, footing="vtf", grid=3, synthesis=False)
    s = c2.scale[0]
    np.testing.assert_allclose(c2.region_factor, cd.region_factor, rtol=1e-12)
    ds = similar(d, s)
    assert ds.velocity_transmission_factors(s * g).min() == pytest.approx(0.5, rel=1e-9)
    np.testing.assert_allclose(c2.volume, [200.0**3], rtol=1e-10)


def test_synthesis_meets_the_requirement_and_its_cost_is_recomputed():
    # Two machines (a re-dimensioned Orthoglide, a linear Delta) at equal volume: each allocation
    # meets P >= 0.99 at every grid pose (closed form here, on the scaled machine built here),
    # binds somewhere, and its cost is sum_k t_ref / t_k over the 60 errors.
    ms = [pkmsens.Orthoglide(L=400.0), pkmsens.LinearDelta()]
    req = {"position": 0.3, "orientation": math.radians(0.25), "probability": 0.99}
    c = pkmsens.compare(ms, grid=2, requirement=req, check_samples=200)
    ref = np.where(IS_ANGLE, math.radians(0.03), 0.05)
    for i, m in enumerate(ms):
        t = c.allocated[i][[c.types.index(s[:-1]) for s in RAW]]
        assert c.cost[i] == pytest.approx(np.sum(ref / t), rel=1e-9)
        s = c.scale[i]
        mi = similar(m, s)
        ws = m.workspace_info
        lo, hi = np.array(ws["lo"]), np.array(ws["hi"])
        g = (
            box_grid(lo, hi, 2)
            if ws["type"] == "box"
            else cylinder_grid((lo[:2] + hi[:2]) / 2, ws["radius"], lo[2], hi[2], 2)
        )
        pp, po = mi.probability(s * g, pkmsens.Tolerances(values=t), 0.3, math.radians(0.25))
        worst = min(pp.min(), po.min())
        assert worst >= 0.99 - 1e-6
        assert worst <= 0.99 + 1e-3  # binds
        assert c.cost[i] < c.baseline_cost[i]
    assert c.least_sensitive == c.labels[int(np.argmin(c.cost))]
    assert c.conclusion.startswith(f"{c.least_sensitive} is the least sensitive of the 2 machines")
    for i, lab in enumerate(c.labels):
        assert f"{lab}: position error" in c.conclusion
        assert c.dominant_position[i][0][0] in c.conclusion
    for q in c.QUANTITIES:
        t = c.table(q)
        assert all(len(r) == len(t["header"]) for r in t["rows"]) and t["rows"]
    # a tolerance at its upper bound (100 t_ref: an error the requirement does not see, dthBz) is
    # marked free, never printed as if it were a tolerance to hold; the others are plain numbers
    rows = {r[0]: r[1:] for r in c.table("synthesis")["rows"]}
    ref_type = {t: (math.radians(0.03) if t.startswith("dth") else 0.05) for t in c.types}
    n_free = 0
    for j, t in enumerate(c.types):
        unit = "deg" if t.startswith("dth") else "mm"
        for i, cell in enumerate(rows[f"{t} ({unit})"]):
            free = c.allocated[i][j] >= 100 * ref_type[t] * (1 - 1e-9)
            n_free += free
            assert cell.startswith("free (>= ") == free, (t, cell)
            if not free:
                float(cell)
    assert n_free >= 2  # dthBz on both machines
    assert "free (>= bound)" in c.table("synthesis")["note"]


def test_three_machines_with_a_re_dimensioned_variant():
    # The prototype, a re-dimensioned Orthoglide (L = 400 mm: its cube follows L, 200 * 400 / 310.58
    # mm a side, so the equal-volume footing scales it by 310.58 / 400) and a linear Delta; every
    # table has a column or row per machine.
    ms = [pkmsens.Orthoglide(), pkmsens.Orthoglide(L=400.0), "linear_delta"]
    c = pkmsens.compare(ms, grid=2, synthesis=False)
    assert c.labels == ("orthoglide", "orthoglide (2)", "linear_delta")
    np.testing.assert_allclose(c.scale[:2], [1.0, 310.58 / 400.0], rtol=1e-12)
    assert c.machines[1].L == pytest.approx(310.58, rel=1e-12)
    for q in c.QUANTITIES:
        t = c.table(q)
        assert all(len(r) == len(t["header"]) for r in t["rows"]) and t["rows"]
    assert c.least_sensitive == c.labels[int(np.argmin(c.worst_case_position_max))]
    assert "largest position worst case" in c.conclusion


def test_machine_files_and_names(monkeypatch, tmp_path):
    path = tmp_path / "my.toml"
    path.write_text("name = 'x'\n")
    calls = []

    def fake_load(p):
        calls.append(p)
        return pkmsens.LinearDelta(L=280.0)

    monkeypatch.setattr(_compare, "load_machine", fake_load)  # compare loads machine files with it
    c = pkmsens.compare([path, "orthoglide"], synthesis=False, grid=2)
    assert calls == [str(path)] and c.labels == ("linear_delta", "orthoglide")
    assert c.machines[0].L == pytest.approx(280.0 * c.scale[0])
    with pytest.raises(ValueError, match="no machine file"):
        pkmsens.compare([str(tmp_path / "missing.toml")], synthesis=False, grid=2)


@pytest.mark.parametrize(
    "kwargs, err, match",
    [
        (dict(machines=["nope"]), ValueError, "unknown machine 'nope'.*orthoglide"),
        (dict(machines="orthoglide"), TypeError, "sequence"),
        (dict(machines=[]), ValueError, "1 to"),
        (dict(machines=[3]), TypeError, r"machines\[0\] must be"),
        (dict(footing="volume"), ValueError, "footing must be one of"),
        (dict(workspace_scale=-1.0), ValueError, "workspace_scale"),
        (dict(workspace_scale=float("nan")), ValueError, "workspace_scale"),
        (dict(workspace_scale=float("inf")), ValueError, "workspace_scale"),
        (dict(workspace_scale="200"), TypeError, "workspace_scale"),
        (dict(vtf=0.5), ValueError, "only used with footing='vtf'"),
        (dict(footing="vtf", vtf=5.0), ValueError, "below vtf=5"),
        (dict(footing="vtf", vtf=0.0), ValueError, "vtf"),
        (dict(tolerances=0.05), TypeError, "Tolerances"),
        (dict(tolerances=pkmsens.Tolerances(distribution="uniform")), ValueError, "normal"),
        (dict(tolerances=pkmsens.Tolerances(parameters="paper")), ValueError, "raw"),
        (dict(requirement={"pos": 0.3}), ValueError, "unknown keys"),
        (dict(requirement={"position": None, "orientation": None}), ValueError, "needs a position"),
        (dict(requirement={"position": 0.3, "probability": 1.5}), ValueError, r"\(0, 1\)"),
        (dict(requirement={"position": -0.3}), ValueError, "position"),
        (dict(requirement=[0.3]), TypeError, "mapping"),
        (dict(grid=1), ValueError, "grid"),
        (dict(grid=99), ValueError, "grid"),
        (dict(grid=3.0), TypeError, "grid"),
        (dict(labels=["a", "a"]), ValueError, "distinct"),
        (dict(labels=["a"]), ValueError, "one entry per machine"),
        (dict(synthesis="yes"), TypeError, "synthesis"),
    ],
)
def test_bad_arguments_are_refused_clearly(kwargs, err, match):
    args = dict(machines=["orthoglide", "linear_delta"], grid=2, synthesis=False)
    args.update(kwargs)
    with pytest.raises(err, match=match):
        pkmsens.compare(**args)


def test_real_machines_and_failures_are_named():
    m = pkmsens.Orthoglide()
    with pytest.raises(TypeError, match="nominal"):
        pkmsens.compare([m.with_errors(np.full(60, 1e-4))], synthesis=False, grid=2)
    with pytest.raises(ValueError, match="machine 'linear_delta'"):
        # an impossible requirement: the synthesis of the second machine fails, and says which
        pkmsens.compare(["linear_delta"], grid=2, requirement={"position": 1e-12}, check_samples=10)


def test_result_is_json_and_picklable():
    import json
    import pickle

    c = pkmsens.compare(["orthoglide", "linear_delta"], grid=2, synthesis=False)
    d = c.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["labels"] == ["orthoglide", "linear_delta"]
    c2 = pickle.loads(pickle.dumps(c))
    np.testing.assert_array_equal(c2.mu_mean, c.mu_mean)
    assert c2.conclusion == c.conclusion
    with pytest.raises(ValueError, match="quantity must be one of"):
        c.table("cost")
    assert "Comparison(" in repr(c) and len(repr(c)) <= 480
    assert _compare.TYPES[:4] == ("dax", "day", "daz", "drho")


# ---- the command line ------------------------------------------------------------------------------------
FAST = ["--grid", "2", "--gap-samples", "20", "--no-synthesis"]


def run_cli(*args):
    from pkmsens import cli

    return cli.main(["compare", *args])


def test_cli_tables_json_and_degrees(capsys):
    import json

    assert run_cli("orthoglide", "orthoglide:L=400", "linear_delta", *FAST) == 0
    out = capsys.readouterr().out
    for title in (
        "Equal footing",
        "Position sensitivity",
        "Orientation sensitivity",
        "model gap",
        "Worst case",
        "Probability",
        "Dominant error types",
        "Conclusion: ",
        "CPU time per machine",
    ):
        assert title in out, title
    assert "orthoglide (2)" in out and "Cheapest tolerances" not in out
    assert (
        run_cli("orthoglide", "linear_delta", *FAST, "--json", "--orientation-deg", "0.5", "--angle-deg", "0.06") == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["requirement"]["orientation"] == pytest.approx(math.radians(0.5))
    c = pkmsens.compare(
        ["orthoglide", "linear_delta"],
        tolerances=pkmsens.Tolerances(length=0.05, angle=math.radians(0.06)),
        requirement={"position": 0.3, "orientation": math.radians(0.5), "probability": 0.99},
        grid=2,
        gap_samples=20,
        synthesis=False,
    )
    np.testing.assert_allclose(d["worst_case_orientation_max"], c.worst_case_orientation_max, rtol=1e-12)
    np.testing.assert_allclose(d["probability_orientation_min"], c.probability_orientation_min, rtol=1e-12)


@pytest.mark.parametrize(
    "args, match",
    [
        (["orthoglide; rm -rf /"], "unknown machine"),
        (["$(reboot)"], "unknown machine"),
        (["orthoglide:L=abc"], "not a number"),
        (["orthoglide:X=3"], "unknown dimension 'X'"),
        (["orthoglide:L=-5"], "orthoglide:L=-5"),
        (["orthoglide", "--grid", "50"], "--grid"),
        (["orthoglide", "--workspace-scale-mm", "-3"], "--workspace-scale-mm"),
        (["orthoglide", "--workspace-scale-mm", "nan"], "--workspace-scale-mm"),
        (["orthoglide", "--workspace-scale-mm", "big"], "--workspace-scale-mm must be a number"),
        (["orthoglide", "--probability", "2"], "--probability"),
        (["orthoglide", "--position-mm", "none", "--orientation-deg", "none"], "not both"),
        (["orthoglide", "--vtf", "0.5"], "--footing vtf"),
        (["orthoglide", "--footing", "vtf", "--vtf", "inf"], "--vtf"),
        (["orthoglide", "--gap-samples", "1"], "--gap-samples"),
        (["orthoglide", "--length-mm", "-1"], "length"),
    ],
)
def test_cli_refuses_bad_arguments_clearly(args, match):
    with pytest.raises(SystemExit) as exc:
        run_cli(*args, "--no-synthesis")
    text = str(exc.value)
    assert text.startswith("error: ") and match in text and "\n" not in text, text


def test_cli_machine_files(monkeypatch, tmp_path, capsys):
    import json

    f = tmp_path / "m.toml"
    f.write_text("name = 'x'\n")
    loaded = []
    monkeypatch.setattr(_compare, "load_machine", lambda p: loaded.append(p) or pkmsens.LinearDelta(L=280.0))
    assert run_cli("orthoglide", "--machine-file", str(f), *FAST, "--json") == 0
    assert loaded == [str(f)] and json.loads(capsys.readouterr().out)["labels"] == ["orthoglide", "linear_delta"]
    assert run_cli(str(f), *FAST, "--json") == 0  # a positional FILE.toml is the same
    assert loaded == [str(f)] * 2
    with pytest.raises(SystemExit, match="--machine-file must be a path ending in .toml"):
        run_cli("--machine-file", str(tmp_path / "m.txt"), *FAST)
    with pytest.raises(SystemExit, match="at least one MACHINE"):
        run_cli(*FAST)

    def needs_sympy(p):
        raise ImportError("No module named 'sympy'")

    monkeypatch.setattr(_compare, "load_machine", needs_sympy)
    with pytest.raises(SystemExit, match="error: machine files need derive and sympy"):
        run_cli(str(f), *FAST)


def test_cli_writes_a_page_with_one_figure_per_quantity(capsys, tmp_path, monkeypatch):
    # The drawing itself is checked once below (and by the report's test); here a stand-in writes
    # each figure file, so that the page, its links and the data are checked quickly.
    from pkmsens.report import compare as page

    drawn = []

    def stand_in(paths, specs, suptitle):
        drawn.append((suptitle, [len(s["series"]) for s in specs]))
        for p in paths:
            pathlib.Path(p).write_bytes(b"\x89PNG\r\n\x1a\n")

    monkeypatch.setattr(page, "panels", stand_in)
    out = tmp_path / "cmp"
    assert run_cli("orthoglide", "linear_delta", *FAST, "--out", str(out)) == 0
    assert "comparison written to" in capsys.readouterr().out
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figs == [
        f"figC{k}_compare_{q}.png"
        for k, q in (
            (1, "footing"),
            (2, "mu"),
            (3, "nu"),
            (4, "gap"),
            (5, "worst_case"),
            (6, "probability"),
            (8, "contributions"),
        )
    ]
    assert len(drawn) == 7 and all(n >= 2 for _, ns in drawn for n in ns)
    html = (out / "index.html").read_text(encoding="utf-8")
    assert "least sensitive" in html and "figures/figC5_compare_worst_case.png" in html
    import json

    d = json.loads((out / "data" / "comparison.json").read_text(encoding="utf-8"))
    assert d["labels"] == ["orthoglide", "linear_delta"]
    # a folder pkmsens did not write is refused before any computation
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    with pytest.raises(SystemExit, match="error: "):
        run_cli("orthoglide", *FAST, "--out", str(other))
    assert (other / "notes.txt").read_text() == "keep"


def test_panels_draws_a_png(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from pkmsens.report import compare as page

    path = tmp_path / "f.png"
    spec = dict(
        xlabels=["a", "b"],
        series=[("m1", [1.0, 2.0], [1.5, 2.5]), ("m2", [0.5, 3.0], None)],
        ylabel="y",
        title="t",
        log=True,
    )
    page.panels([str(path)], [spec, dict(spec, stacked=True, log=False)], "title")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_a_machine_class_without_dimension_arguments_is_rebuilt_by_name():
    class Fixed(pkmsens.Orthoglide):
        def __init__(self):
            super().__init__()

    c = pkmsens.compare([Fixed()], workspace_scale=300.0, grid=2, synthesis=False, gap_samples=10)
    assert c.scale[0] == pytest.approx(1.5) and c.machines[0].L == pytest.approx(1.5 * 310.58)


# ---- stiffness and deflection criteria ---------------------------------------------------------------------
def _k_min(m, P):
    """Smallest eigenvalue of (C_tt)^-1 per pose, C = K^-1 (numpy on m.stiffness)."""
    C = np.linalg.inv(m.stiffness(P))
    return np.array([np.linalg.eigvalsh(np.linalg.inv(c[:3, :3]))[0] for c in C])


def test_stiffness_criteria_against_brute_force_and_machines_without_data():
    c = pkmsens.compare(["orthoglide", "linear_delta", "urane_sx"], grid=2, synthesis=False, stiffness=True)
    e = c.elastic
    assert e["available"] == [True, True, False]
    for i in (0, 1):
        m = c.machines[i]
        G = np.asarray(m.workspace_grid(2))
        k = _k_min(m, G)
        assert e["stiffness_min"][i] == pytest.approx(k.min(), rel=1e-10)
        np.testing.assert_allclose(e["stiffness_min_pose"][i], G[int(np.argmin(k))])
        C = np.linalg.inv(m.stiffness(G))
        kr = min(np.linalg.eigvalsh(np.linalg.inv(x[3:, 3:]))[0] for x in C)
        assert e["rotational_stiffness_min"][i] == pytest.approx(kr, rel=1e-10)
        assert e["deflection_max"][i] is None and e["meets"][i] is None
    assert e["stiffness_min"][2] is None and "no elastic data" in e["notes"][2]
    t = c.table("stiffness")
    assert len(t["rows"]) == 3 and all(len(r) == len(t["header"]) for r in t["rows"])
    assert t["rows"][2][-2] == "-" and "no elastic data" in t["rows"][2][-1]  # no requirement: nothing to meet
    plain3 = pkmsens.compare(["orthoglide", "linear_delta", "urane_sx"], grid=2, synthesis=False)
    assert c.conclusion == plain3.conclusion and "Elastic requirement" not in c.conclusion  # no requirement
    assert c.worst_case_position_max.tolist() == plain3.worst_case_position_max.tolist()
    json_ok = c.to_dict()
    assert json_ok["elastic"]["available"] == [True, True, False]
    # without the criteria: no field in the JSON (the schema of compare --json is unchanged)
    plain = pkmsens.compare(["orthoglide"], grid=2, synthesis=False)
    assert plain.elastic is None and "elastic" not in plain.to_dict()
    with pytest.raises(ValueError, match="no stiffness criteria"):
        plain.table("stiffness")


def test_stiffness_requirement_ranks_the_machines_that_meet_it():
    base = pkmsens.compare(["orthoglide", "linear_delta"], grid=2, synthesis=False, stiffness=True)
    k = base.elastic["stiffness_min"]
    need = 0.5 * (k[0] + k[1])
    stiff, soft = (0, 1) if k[0] > k[1] else (1, 0)
    req = {"position": 0.3, "orientation": math.radians(0.25), "probability": 0.99, "stiffness": need}
    c = pkmsens.compare(["orthoglide", "linear_delta"], grid=2, synthesis=False, requirement=req)
    assert c.elastic["meets"][stiff] is True and c.elastic["meets"][soft] is False
    rows = c.table("stiffness")["rows"]
    assert rows[stiff][-2] == "yes" and rows[soft][-2] == "no" and "k_t" in rows[soft][-1]
    assert c.least_sensitive == c.labels[stiff]
    assert "Elastic requirement: met by " + c.labels[stiff] in c.conclusion
    assert c.requirement["stiffness"] == need
    # a requirement no machine meets: the ranking is the plain one
    req["stiffness"] = 10 * max(k)
    c2 = pkmsens.compare(["orthoglide", "linear_delta"], grid=2, synthesis=False, requirement=req)
    assert c2.least_sensitive == base.least_sensitive and "met by none" in c2.conclusion


def test_wrench_gives_the_deflection_and_loads_the_synthesis():
    w = np.array([0.0, 0.0, -200.0, 0.0, 0.0, 0.0])
    c = pkmsens.compare(["orthoglide"], grid=2, wrench=w, check_samples=200, requirement={"position": 0.3})
    m = c.machines[0]
    G = np.asarray(m.workspace_grid(2))
    x = np.linalg.solve(m.stiffness(G), w)
    dp = np.linalg.norm(x[:, :3], axis=1)
    assert c.elastic["deflection_max"][0] == pytest.approx(dp.max(), rel=1e-10)
    assert c.elastic["rotation_max"][0] == pytest.approx(np.linalg.norm(x[:, 3:], axis=1).max(), rel=1e-10)
    a = c.allocations[0]
    assert a.requirement["wrench"] == list(w) and c.elastic["synthesis_under_load"] == [True]
    free = pkmsens.compare(["orthoglide"], grid=2, check_samples=200, requirement={"position": 0.3})
    assert c.cost[0] > free.cost[0]  # less is left to the tolerances
    # a deflection requirement needs a wrench; an impossible load gives an infinite cost, not an error
    with pytest.raises(ValueError, match="needs a wrench"):
        pkmsens.compare(["orthoglide"], grid=2, synthesis=False, requirement={"position": 0.3, "deflection": 0.01})
    heavy = pkmsens.compare(["orthoglide"], grid=2, wrench=100 * w, check_samples=50, requirement={"position": 0.3})
    assert np.isposinf(heavy.cost[0]) and "deflection alone" in heavy.elastic["notes"][0]
    t = heavy.table("synthesis")
    assert t["rows"][0][1] == "-"
    with pytest.raises(ValueError, match=r"wrench must have shape \(6,\)"):
        pkmsens.compare(["orthoglide"], grid=2, synthesis=False, wrench=np.zeros((2, 6)))
    # a machine without elastic data: its synthesis without the load, and a note that says so
    mixed = pkmsens.compare(["urane_sx"], grid=2, wrench=w, check_samples=50, requirement={"position": 0.3})
    assert mixed.elastic["synthesis_under_load"] == [False] and np.isfinite(mixed.cost[0])
    assert "its synthesis is without the load" in mixed.elastic["notes"][0]
    assert "wrench" not in mixed.allocations[0].requirement
