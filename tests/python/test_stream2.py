"""The two random streams from Python (docs/math.md#random-stream-2 and #monte-carlo).

The draws are checked against an independent numpy implementation of each stream written from
its definition (Philox4x64-10 and Box-Muller for stream 1; Philox4x32-10 and the ziggurat's
rectangle test for stream 2, whose table is parsed from the generated header and checked against
its equations in tests/cpp/test_stream2.cpp), through the samples Monte Carlo keeps; and the
statistics against the closed-form probability. Stream 1 stays the default and unchanged."""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest

import pkmsens

M32 = np.uint64(0xFFFFFFFF)


def _mulhilo64(a: int, b: np.ndarray):
    """(hi, lo) of the 128-bit products a * b, b uint64, from 32-bit halves."""
    a_lo, a_hi = np.uint64(a & 0xFFFFFFFF), np.uint64(a >> 32)
    b_lo, b_hi = b & M32, b >> np.uint64(32)
    p00, p01, p10, p11 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    t = p10 + (p00 >> np.uint64(32))
    u = p01 + (t & M32)
    hi = p11 + (t >> np.uint64(32)) + (u >> np.uint64(32))
    lo = (u << np.uint64(32)) | (p00 & M32)
    return hi, lo


def philox4x64(c, key):
    """Philox4x64-10 of the counters c (4 uint64 arrays) and key (2 ints)."""
    c0, c1, c2, c3 = (np.asarray(x, dtype=np.uint64).copy() for x in c)
    k0, k1 = key
    for r in range(10):
        if r:
            k0, k1 = (k0 + 0x9E3779B97F4A7C15) % 2**64, (k1 + 0xBB67AE8584CAA73B) % 2**64
        hi0, lo0 = _mulhilo64(0xD2E7470EE14C6C93, c0)
        hi1, lo1 = _mulhilo64(0xCA5A826395121157, c2)
        c0, c1, c2, c3 = hi1 ^ c1 ^ np.uint64(k0), lo1, hi0 ^ c3 ^ np.uint64(k1), lo0
    return c0, c1, c2, c3


def philox4x32(c, key):
    """Philox4x32-10 of the counters c (4 arrays of 32-bit values, as uint64) and key (2 ints)."""
    c0, c1, c2, c3 = (np.asarray(x, dtype=np.uint64) & M32 for x in c)
    k0, k1 = key
    for r in range(10):
        if r:
            k0, k1 = (k0 + 0x9E3779B9) % 2**32, (k1 + 0xBB67AE85) % 2**32
        p0 = np.uint64(0xD2511F53) * c0
        p1 = np.uint64(0xCD9E8D57) * c2
        c0, c1, c2, c3 = (
            (p1 >> np.uint64(32)) ^ c1 ^ np.uint64(k0),
            p1 & M32,
            (p0 >> np.uint64(32)) ^ c3 ^ np.uint64(k1),
            p0 & M32,
        )
    return c0, c1, c2, c3


def test_philox_references_reproduce_random123_known_answers():
    z = np.zeros(1, dtype=np.uint64)
    out = philox4x32((z, z, z, z), (0, 0))
    assert [int(w[0]) for w in out] == [0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8]
    out = philox4x64((z, z, z, z), (0, 0))
    assert [int(w[0]) for w in out] == [0x16554D9ECA36314C, 0xDB20FE9D672D0FDC, 0xD7E772CEE186176B, 0x7E68B68AEC7BA23B]


def stream1_normals(seed: int, first: int, n: int, k: int) -> np.ndarray:
    """(n, k) standard normals of stream 1 (Box-Muller with numpy's log, cos, sin)."""
    i = np.arange(first, first + n, dtype=np.uint64)
    out = np.empty((n, k))
    zero = np.zeros(n, dtype=np.uint64)
    for j in range((k + 3) // 4):
        w = philox4x64((i, zero + np.uint64(j), zero, zero), (seed, 0x706B6D73656E7331))
        for h in range(2):
            a, b = w[2 * h], w[2 * h + 1]
            u = ((a >> np.uint64(32)).astype(float) + ((a & M32).astype(float) + 0.5) * 2.0**-32) * 2.0**-32
            radius = np.sqrt(-2.0 * np.log(u))
            f = ((b >> np.uint64(10)) & np.uint64(0x000FFFFFFFFFFFFF)).astype(float) * 2.0**-52 + 1.0
            theta = (f - 1.5) * (np.pi / 2) + (b >> np.uint64(62)).astype(float) * (np.pi / 2)
            p = 2 * j + h
            for q, val in ((2 * p, radius * np.cos(theta)), (2 * p + 1, radius * np.sin(theta))):
                if q < k:
                    out[:, q] = val
    return out


def _ziggurat_table(root):
    text = (root / "generated" / "pkmsens" / "ziggurat_table.hpp").read_text()
    body = text[text.index("kZigguratX[") :]
    body = body[: body.index("};")]
    return np.array([float.fromhex(x) for x in re.findall(r"-?0x[0-9a-fA-F.]+p[+-]?\d+", body)])


def stream2_normals(seed: int, first: int, n: int, k: int, X: np.ndarray):
    """(n, k) standard normals of stream 2 by the rectangle test, and where it accepted them (the
    rest take the scalar slow path, not reproduced here)."""
    i = np.arange(first, first + n, dtype=np.uint64)
    out, ok = np.empty((n, k)), np.empty((n, k), dtype=bool)
    for j in range((k + 1) // 2):
        w = philox4x32(
            (i & M32, i >> np.uint64(32), np.full(n, j, dtype=np.uint64), np.zeros(n, np.uint64)),
            (seed & 0xFFFFFFFF, seed >> 32),
        )
        for h in range(2):
            if 2 * j + h >= k:
                continue
            V = w[2 * h] | (w[2 * h + 1] << np.uint64(32))
            layer = (V & np.uint64(1023)).astype(np.int64)
            u = ((V >> np.uint64(12)).astype(float) + 0.5) * 2.0**-52
            x = u * X[layer]
            sign = np.where((V >> np.uint64(10)) & np.uint64(1), -1.0, 1.0)
            out[:, 2 * j + h] = sign * x
            ok[:, 2 * j + h] = x < X[layer + 1]
    return out, ok


@pytest.fixture(scope="module")
def linear_case(og):
    tol = pkmsens.Tolerances()
    d = og.dvm(og.Q2)
    return tol, np.vstack([d.J_raw, d.J_theta_raw])


@pytest.mark.parametrize("stream", [1, 2])
def test_kept_samples_are_the_streams_definition(og, linear_case, root, stream):
    """The 60 raw errors of each sample are the stream's normals times sigma (independent numpy
    implementations); the kept samples are X e."""
    tol, X6 = linear_case
    seed, first, n = 0x1234_5678_9ABC_DEF0, 2**32 - 500, 1000  # across the counter's high word
    r = og.monte_carlo(
        og.Q2, tol, n=n, seed=seed, first_sample=first, keep_samples=True, gaussian_shortcut=False, stream=stream
    )
    assert r.stream == stream
    if stream == 1:
        z, ok = stream1_normals(seed, first, n, 60), np.ones((n, 60), dtype=bool)
    else:
        z, ok = stream2_normals(seed, first, n, 60, _ziggurat_table(root))
    rows = ok.all(axis=1)
    assert rows.sum() > 0.6 * n  # most samples take the fast path everywhere (0.9957^60 = 0.77)
    expected = (z * tol.sigma) @ X6.T
    got = r.samples
    scale = np.abs(expected[rows]).max(axis=0)
    assert np.all(np.abs(got[rows] - expected[rows]) <= 1e-12 * scale)


def test_stream2_statistics_match_the_closed_form(og):
    tol = pkmsens.Tolerances(stream=2)
    p_closed = og.probability(og.Q2, tol)[0]
    for shortcut, n in ((True, 2_000_000), (False, 400_000)):
        r = og.monte_carlo(og.Q2, tol, n=n, seed=7, gaussian_shortcut=shortcut)
        assert r.stream == 2
        assert abs(r.p_position - p_closed) < 4.5 * r.se_position, (shortcut, r.p_position, p_closed)


@pytest.mark.parametrize("distribution", ["uniform", "truncnormal"])
def test_stream2_bounded_distributions_agree_with_stream1(og, distribution):
    n = 300_000
    res = [og.monte_carlo(og.Q2, pkmsens.Tolerances(distribution=distribution, stream=s), n=n, seed=3) for s in (1, 2)]
    se = np.hypot(res[0].se_position, res[1].se_position)
    assert abs(res[0].p_position - res[1].p_position) < 4.5 * se
    assert res[0].p_position != res[1].p_position  # other numbers


def test_stream2_exact_model_agrees_with_stream1(og):
    n = 40_000
    a, b = (og.monte_carlo(og.Q2, pkmsens.Tolerances(), n=n, seed=5, model="exact", stream=s) for s in (1, 2))
    assert b.stream == 2 and b.n_failed == 0
    se = np.hypot(a.std[0], b.std[0]) / np.sqrt(n)
    assert abs(a.mean[0] - b.mean[0]) < 4.5 * se


def test_stream2_reproduces_across_threads_splits_and_batches(og):
    tol = pkmsens.Tolerances(stream=2)
    kw = dict(n=300_000, seed=11, histogram_range=(0.5, 0.004))
    one = og.monte_carlo(og.Q2, tol, threads=1, **kw)
    assert one == og.monte_carlo(og.Q2, tol, threads=2, **kw)
    half = dict(kw, n=150_000)
    a = og.monte_carlo(og.Q2, tol, **half)
    b = og.monte_carlo(og.Q2, tol, first_sample=150_000, **half)
    assert pkmsens.MonteCarloResult.merge(a, b) == one
    poses = np.array([og.Q2, og.Q1, [10.0, -5.0, 3.0]])
    batch = og.monte_carlo(poses, tol, n=2000, seed=4, threads=2)
    for k, p in enumerate(poses):
        assert batch[k] == og.monte_carlo(p, tol, n=2000, seed=4, threads=1)


def test_stream_choice_per_call_and_in_tolerances(og):
    t1, t2 = pkmsens.Tolerances(), pkmsens.Tolerances(stream=2)
    kw = dict(n=5000, seed=2)
    default = og.monte_carlo(og.Q2, t1, **kw)
    assert default.stream == 1 and default == og.monte_carlo(og.Q2, t1, stream=1, **kw)
    assert og.monte_carlo(og.Q2, t2, **kw) == og.monte_carlo(og.Q2, t1, stream=2, **kw)
    over = og.monte_carlo(og.Q2, t2, stream=1, **kw)  # the call overrides the tolerances
    assert over.stream == 1 and over.p_position == default.p_position
    other = og.monte_carlo(og.Q2, t2, first_sample=5000, **kw)
    with pytest.raises(ValueError, match="stream"):
        pkmsens.MonteCarloResult.merge(og.monte_carlo(og.Q2, t1, **kw), other)


def test_tolerances_stream_attribute_and_pickles():
    t2 = pkmsens.Tolerances(stream=2)
    assert t2.stream == 2 and "stream=2" in repr(t2)
    assert t2 != pkmsens.Tolerances() and pickle.loads(pickle.dumps(t2)) == t2
    old = pkmsens.Tolerances()
    state = old.__getstate__()
    del state["_stream"]  # a Tolerances pickled before there were two streams
    fresh = pkmsens.Tolerances.__new__(pkmsens.Tolerances)
    fresh.__setstate__(state)
    assert fresh.stream == 1 and fresh == old


@pytest.mark.parametrize(
    "bad, error", [(0, ValueError), (3, ValueError), (2.0, TypeError), ("2", TypeError), (True, TypeError)]
)
def test_bad_streams_are_refused(og, bad, error):
    with pytest.raises(error, match="stream"):
        pkmsens.Tolerances(stream=bad)
    with pytest.raises(error, match="stream"):
        og.monte_carlo(og.Q2, pkmsens.Tolerances(), n=10, stream=bad)
