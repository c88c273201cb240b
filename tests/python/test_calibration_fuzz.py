"""Fuzzing of the calibration API (hypothesis): every call returns finite numbers or raises
ValueError / TypeError with a message; nothing else escapes and nothing crashes."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pkmsens
from pkmsens import Measurements

OG = pkmsens.Orthoglide()
LD = pkmsens.LinearDelta()
GOOD_RHO = OG.inverse_kinematics(OG.calibration_grid(3))

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
small = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
values = st.one_of(
    floats,
    st.integers(-(10**20), 10**20),
    st.text(max_size=3),
    st.none(),
    st.booleans(),
    st.lists(floats, max_size=7),
    st.lists(st.lists(small, min_size=3, max_size=3), max_size=4),
    st.lists(st.lists(floats, min_size=1, max_size=4), max_size=3),
)
errors = st.one_of(values, st.lists(st.floats(min_value=-2.0, max_value=2.0), min_size=60, max_size=60))
CALLS = 0


def api(fn, *args, **kw):
    global CALLS
    CALLS += 1
    try:
        out = fn(*args, **kw)
    except (ValueError, TypeError) as exc:
        assert str(exc), f"empty message from {fn}"
        return None
    for a in out if isinstance(out, tuple) else (out,):
        if isinstance(a, np.ndarray) and a.dtype.kind == "f":
            assert np.all(np.isfinite(a)), f"{fn} returned non-finite numbers"
    return out


FAST = settings(max_examples=250, deadline=None, suppress_health_check=list(HealthCheck))


@FAST
@given(e=errors, rho=values, p=values, machine=st.sampled_from([OG, LD]))
def test_real_machine(e, rho, p, machine):
    real = api(machine.with_errors, e)
    if real is None:
        return
    api(real.forward_kinematics, rho)
    api(real.pose, rho)
    api(real.inverse_kinematics, p)
    api(real.jacobian, rho)
    api(real.measure, "position", rho, noise=0.01)


@FAST
@given(rho=values, p=values, sigma=values, kind=st.sampled_from(["positions", "heights", "distances", "poses"]))
def test_measurements(rho, p, sigma, kind):
    ctor = getattr(Measurements, kind)
    if kind == "positions":
        m = api(ctor, rho, p, sigma)
    elif kind == "heights":
        m = api(ctor, rho, p, sigma)
    elif kind == "distances":
        m = api(ctor, rho, p, [1.0] * 4, sigma)
    else:
        m = api(ctor, rho, p, p, sigma, sigma)
    if m is not None and len(m):
        api(OG.identifiability, m)
        api(OG.identify, m)


@FAST
@given(
    k=st.one_of(st.integers(-3, 40), values),
    kind=st.one_of(st.sampled_from(["position", "pose", "height", "distance"]), values),
    criterion=st.one_of(st.sampled_from(["D", "E"]), values),
)
def test_design(k, kind, criterion):
    api(OG.design_calibration, OG.calibration_grid(3), kind=kind, k=k, criterion=criterion)


@FAST
@given(
    prior=st.one_of(st.none(), values, st.just(pkmsens.Tolerances())),
    parameters=st.one_of(st.none(), values),
    nuisance=st.one_of(st.none(), st.sampled_from(["frame", "bed", ("frame", "bed")]), values),
)
def test_identify_arguments(prior, parameters, nuisance):
    meas = OG.with_errors(np.zeros(60)).measure("position", GOOD_RHO, noise=0.005)
    api(OG.identify, meas, prior=prior, parameters=parameters, nuisance=nuisance)


SMALL = settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
LABELS = st.one_of(st.sampled_from(["drho1", "dthAy", "length", "angle", "dL1", "x", ""]), st.text(max_size=5))


@SMALL
@given(entries=st.one_of(values, st.dictionaries(LABELS, values, max_size=4)))
def test_prior_from_sigmas(entries):
    from pkmsens import priors

    out = api(priors.from_sigmas, entries)
    if out is not None:
        assert np.all(np.isfinite(out.sigma)) and np.all(out.sigma >= 0)


@SMALL
@given(text=st.text(max_size=120), ext=st.sampled_from([".toml", ".csv", ".txt"]))
def test_prior_files(tmp_path_factory, text, ext):
    from pkmsens import priors

    path = tmp_path_factory.mktemp("prior") / f"p{ext}"
    path.write_text(text, encoding="utf-8")
    out = api(priors.load, path)
    if out is not None:
        assert np.all(np.isfinite(out.sigma))


@SMALL
@given(radius=values, angles=values, arms=values, endstops=values)
def test_firmware_config(radius, angles, arms, endstops):
    from pkmsens import firmware

    cfg = api(firmware.FirmwareConfig, radius, angles, arms, endstops)
    if cfg is not None:
        api(cfg.klipper_config)
        api(cfg.marlin)
        api(cfg.reprap)
        api(cfg.carriage_heights, [[0.0, 0.0, 0.0]])


def test_zz_call_count():
    assert CALLS >= 1000, CALLS
