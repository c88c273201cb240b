"""Pickling (every machine, Tolerances and result round-trips and compares equal) and data by
label (Tolerances from a mapping or a pandas Series, to_dataframe(), mu/nu labels)."""

import pickle

import numpy as np
import pytest

import pkmsens
from pkmsens import _labels


def machines_to_test():
    out = [
        pkmsens.Orthoglide(),
        pkmsens.Orthoglide(L=300.0, d=70.0, r=25.0, a=400.0),
        pkmsens.LinearDelta(),
        pkmsens.LinearDelta(L=250.0, R_a=150.0),
    ]
    out += [pkmsens.machine(info["name"]) for info in pkmsens.machines()]
    return out


@pytest.mark.parametrize("m", machines_to_test(), ids=repr)
def test_machine_round_trip(m):
    for protocol in (2, pickle.HIGHEST_PROTOCOL):
        m2 = pickle.loads(pickle.dumps(m, protocol=protocol))
        assert m2 == m and hash(m2) == hash(m)
        assert type(m2).__name__ == type(m).__name__ and m2.name == m.name
        assert m2.dimensions == m.dimensions
        # The copy computes the same numbers (a check independent of __eq__).
        p = m.points[next(iter(m.points))]
        np.testing.assert_array_equal(m2.linkage_sensitivity(p), m.linkage_sensitivity(p))
        np.testing.assert_array_equal(m2.raw_jacobian(p), m.raw_jacobian(p))


def test_machine_equality_sees_dimensions_and_kind():
    assert pkmsens.Orthoglide() == pkmsens.Orthoglide()
    assert pkmsens.Orthoglide(L=300.0) != pkmsens.Orthoglide()
    assert pkmsens.Orthoglide() != pkmsens.LinearDelta()
    assert pkmsens.Orthoglide() == pkmsens.machine("orthoglide")
    assert len({pkmsens.Orthoglide(), pkmsens.Orthoglide(), pkmsens.LinearDelta()}) == 2


def test_machine_with_errors_round_trip(rng):
    m = pkmsens.Orthoglide().with_errors(rng.normal(0, 0.01, 60))
    m2 = pickle.loads(pickle.dumps(m))
    assert m2 == m and m2 != pkmsens.Orthoglide()
    assert m2 != pkmsens.Orthoglide().with_errors(np.zeros(60))
    rho = pkmsens.Orthoglide().inverse_kinematics(pkmsens.Orthoglide().O)
    np.testing.assert_array_equal(m2.forward_kinematics(rho), m.forward_kinematics(rho))


def tolerance_sets():
    rng = np.random.default_rng(3)
    return [
        pkmsens.Tolerances(),
        pkmsens.Tolerances(length=0.02, angle=1e-4, distribution="uniform"),
        pkmsens.Tolerances(values=rng.uniform(0, 0.05, 60), distribution="truncnormal", k_sigma=2.0),
        pkmsens.Tolerances(parameters="paper", values=rng.uniform(0, 0.05, 33)),
    ]


@pytest.mark.parametrize("tol", tolerance_sets(), ids=repr)
def test_tolerances_round_trip(tol):
    t2 = pickle.loads(pickle.dumps(tol))
    assert t2 == tol and hash(t2) == hash(tol)
    assert not t2.values.flags.writeable
    np.testing.assert_array_equal(t2.sigma, tol.sigma)
    assert pkmsens.Tolerances(length=0.05) != pkmsens.Tolerances(length=0.04)


def test_results_round_trip(og):
    P = np.array([og.Q1, og.O, og.Q2])
    tol = pkmsens.Tolerances()
    results = [
        og.worst_case(og.Q2, tol),
        og.worst_case(P, tol),
        og.dvm(og.Q2),
        og.dvm(P),
        og.worst_case(og.O, pkmsens.Tolerances(parameters="paper")),
    ]
    for r in results:
        r2 = pickle.loads(pickle.dumps(r))
        assert r2 == r
        for f in r.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(r2, f), getattr(r, f))
    # Equality sees every field (a changed copy differs).
    w = results[0]
    w2 = pickle.loads(pickle.dumps(w))
    object.__setattr__(w2, "position_errors", w2.position_errors + 1e-300 + 1e-12)
    assert w2 != w
    assert results[0] != results[1]


def test_array_equality_helper():
    assert _labels.same({"a": np.array([1.0, np.nan])}, {"a": np.array([1.0, np.nan])})
    assert not _labels.same(np.zeros(3), np.zeros(4))
    assert not _labels.same(np.zeros(3), np.zeros(3, dtype=int))
    assert not _labels.same((1.0, 2.0), (1.0, 2.5))
    assert _labels.same(float("nan"), float("nan"))


# ---- data by label ------------------------------------------------------------------------
def test_mapping_by_label_equals_array_by_position(rng):
    for parameters, labels in (("raw", pkmsens.RAW_PARAMETERS), ("paper", pkmsens.POSITION_PARAMETERS)):
        vals = rng.uniform(0.001, 0.05, len(labels))
        by_pos = pkmsens.Tolerances(values=vals, parameters=parameters)
        order = rng.permutation(len(labels))
        mapping = {labels[i]: vals[i] for i in order}  # shuffled insertion order
        by_label = pkmsens.Tolerances(values=mapping, parameters=parameters)
        np.testing.assert_array_equal(by_label.values, vals)
        assert by_label == by_pos


def test_series_by_label_not_by_position(rng, og):
    pd = pytest.importorskip("pandas")
    labels = pkmsens.RAW_PARAMETERS
    vals = rng.uniform(0.001, 0.05, 60)
    s = pd.Series(vals, index=labels)
    shuffled = s.sample(frac=1.0, random_state=7)
    assert list(shuffled.index) != list(labels)
    tol = pkmsens.Tolerances(values=shuffled)
    np.testing.assert_array_equal(tol.values, vals)
    # The shuffled Series gives the worst case of the right tolerances, not of the shuffled array.
    right = og.worst_case(og.Q2, pkmsens.Tolerances(values=vals)).position
    wrong = og.worst_case(og.Q2, pkmsens.Tolerances(values=shuffled.to_numpy())).position
    assert og.worst_case(og.Q2, tol).position == right and wrong != right
    # to_series() reads back by label.
    assert pkmsens.Tolerances(values=tol.to_series()) == tol
    df = tol.to_dataframe()
    assert list(df.index) == list(labels) and np.allclose(df["sigma"], tol.sigma)
    assert df.loc["dthAx1", "angle"] and not df.loc["dax1", "angle"]


def test_unknown_missing_and_duplicate_labels():
    labels = pkmsens.RAW_PARAMETERS
    full = dict.fromkeys(labels, 0.01)
    with pytest.raises(ValueError, match="unknown labels 'dL1'"):
        pkmsens.Tolerances(values={**full, "dL1": 0.01})  # a paper label among raw ones
    missing = dict(full)
    del missing["dax2"], missing["dthBz3"]
    with pytest.raises(ValueError, match="2 labels missing: dax2, dthBz3"):
        pkmsens.Tolerances(values=missing)
    with pytest.raises(ValueError, match="unknown labels"):
        pkmsens.Tolerances(values={"x": 1.0})
    with pytest.raises(TypeError, match="must be a real number"):
        pkmsens.Tolerances(values={**full, "dax1": "0.1"})
    pd = pytest.importorskip("pandas")
    with pytest.raises(ValueError, match="unknown labels 0, 1"):
        pkmsens.Tolerances(values=pd.Series(np.full(60, 0.01)))  # an unlabelled Series is not read by position
    dup = pd.Series([0.01] * 61, index=list(labels) + ["dax1"])
    with pytest.raises(ValueError, match="duplicate labels dax1"):
        pkmsens.Tolerances(values=dup)
    with pytest.raises(ValueError, match=r"values\[0\] \(dax1\) must be finite and >= 0"):
        pkmsens.Tolerances(values={**full, "dax1": -1.0})


def test_mu_nu_labels(og):
    assert pkmsens.MU_LABELS == ("dL", "dex", "dey", "dez", "dthAx", "dthAy", "dthAz", "dl", "dm", "dgx", "dgy")
    assert pkmsens.NU_LABELS == ("dl", "dm", "dthAx", "dthAy", "dgx", "dgy")
    assert len(og.mu(og.Q2)) == len(pkmsens.MU_LABELS) and len(og.nu(og.Q2)) == len(pkmsens.NU_LABELS)
    # nu's labels are the orientation parameters of leg 1; mu's the position parameters of leg 1.
    assert tuple(s + "1" for s in pkmsens.NU_LABELS) == pkmsens.ORIENTATION_PARAMETERS[:6]
    assert tuple(s + "1" for s in pkmsens.MU_LABELS) == pkmsens.POSITION_PARAMETERS[:11]


def test_dataframes(og):
    pytest.importorskip("pandas")
    P = np.array([og.O, og.Q2])
    d = og.dvm(og.Q2)
    df = d.to_dataframe("J")
    assert list(df.index) == ["p_x", "p_y", "p_z"] and list(df.columns) == list(pkmsens.POSITION_PARAMETERS)
    # J's dL1 column is the linkage sensitivity's L1 column (an independent route).
    C = og.linkage_sensitivity(og.Q2)
    np.testing.assert_allclose(
        df["dL1"].to_numpy(), C[:, list(pkmsens.LINKAGE_PARAMETERS).index("L1")], rtol=1e-9, atol=1e-12
    )
    dt = d.to_dataframe("J_theta_raw")
    assert list(dt.index) == ["theta_x", "theta_y", "theta_z"] and dt.shape == (3, 60)
    assert d.to_dataframe("J_pp").shape == (3, 21) and "dthAz1" in d.to_dataframe("J_pp").columns
    db = og.dvm(P).to_dataframe("J_raw")
    assert db.shape == (6, 60) and db.index.names == ["pose", "output"]
    np.testing.assert_array_equal(db.loc[1].to_numpy(), d.J_raw)
    with pytest.raises(ValueError, match="matrix must be one of"):
        d.to_dataframe("C")
    tol = pkmsens.Tolerances()
    w = og.worst_case(og.Q2, tol)
    wd = w.to_dataframe()
    assert list(wd.index) == list(pkmsens.RAW_PARAMETERS)
    # The maximising error vector attains the worst case through the raw Jacobian.
    np.testing.assert_allclose(np.linalg.norm(d.J_raw @ wd["position_errors"].to_numpy()), w.position, rtol=1e-9)
    assert wd.attrs["position"] == w.position
    wb = og.worst_case(P, tol).to_dataframe()
    assert wb.shape == (120, 2) and wb.index.names == ["pose", "parameter"]


def test_to_dataframe_without_pandas_says_how(monkeypatch, og):
    import builtins

    real_import = builtins.__import__

    def no_pandas(name, *a, **k):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("no pandas")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r'pip install "pkmsens\[pandas\]"'):
        og.dvm(og.O).to_dataframe()


def test_synthesis_and_workspace_results_round_trip(og):
    tol = pkmsens.Tolerances()
    results = [
        og.contributions(og.Q2, tol),
        og.contributions(og.workspace_grid(2), tol),
        og.worst_pose(tol, measure="position", n=3),
    ]
    for r in results:
        r2 = pickle.loads(pickle.dumps(r))
        assert r2 == r
        for f in r.__dataclass_fields__:
            assert _labels.same(getattr(r2, f), getattr(r, f)), f
    assert results[0] != og.contributions(og.O, tol)
