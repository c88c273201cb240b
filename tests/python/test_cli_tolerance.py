"""pkmsens tolerance / allocate / design-report: outputs checked against the library's own
independent paths (worst case, closed-form probability), negative coordinates, --dims, --help,
bad input, and the design report written and read back."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

import pkmsens
from pkmsens import cli


def run(*args, check=True):
    r = subprocess.run(
        [sys.executable, "-W", "error", "-m", "pkmsens", *args], capture_output=True, text=True, timeout=300
    )
    if check:
        assert r.returncode == 0, r.stderr
    return r


def test_tolerance_command_negative_pose_and_numbers(capsys):
    assert (
        cli.main(
            [
                "tolerance",
                "--pose",
                "-73.21,-73.21,-73.21",
                "--length-mm",
                "0.05",
                "--angle-deg",
                "0.03",
                "--position-mm",
                "0.3",
                "--orientation-deg",
                "0.25",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances(length=0.05, angle=math.radians(0.03))
    wc = m.worst_case(m.Q1, tol)
    assert f"|dp| <= {wc.position:.5f} mm" in out
    assert f"|dtheta| <= {math.degrees(wc.orientation):.5f} deg" in out
    pp, po = m.probability(m.Q1, tol, position=0.3, orientation=math.radians(0.25))
    assert f"P(|dp| <= 0.3 mm) = {pp:.6f}" in out and f"P(|dtheta| <= 0.25 deg) = {po:.6f}" in out
    assert "top contributions" in out and "dax1" in out


def test_tolerance_dims_change_the_machine(capsys):
    cli.main(["tolerance", "--machine", "linear_delta", "--dims", "L=300,d=60", "--pose", "0,0,100"])
    out = capsys.readouterr().out
    m = pkmsens.LinearDelta(L=300, d=60)
    wc = m.worst_case([0, 0, 100], pkmsens.Tolerances())
    assert "L=300" in out and f"|dp| <= {wc.position:.5f} mm" in out


def test_allocate_command(capsys, tmp_path):
    cost = tmp_path / "cost.json"
    cost.write_text(json.dumps({"model": "reciprocal", "b": {"dL1": 0.1, "dL2": 0.1}}))
    assert (
        cli.main(["allocate", "--position-mm", "0.05", "--probability", "0.99", "--grid", "5", "--cost", str(cost)])
        == 0
    )
    out = capsys.readouterr().out
    m = pkmsens.Orthoglide()
    a = m.allocate_tolerances(
        position=0.05,
        probability=0.99,
        grid=5,
        cost={"model": "reciprocal", "b": {"dL1": 0.1, "dL2": 0.1}},
        check_samples=200,
    )
    assert f"dthAy    {math.degrees(a.groups['dthAy']):12.6f}" in out
    ratio = float(re.search(r"ratio (\d\.\d+)", out).group(1))
    assert ratio == pytest.approx(a.cost_ratio, abs=1e-3)
    assert "(126.790, 126.790, 126.790)" in out and "holds" in out


@pytest.mark.parametrize(
    "args, message",
    [
        (["allocate", "--position-mm", "-0.05"], r"--position-mm must be a finite number in \(0, 1000\] mm"),
        (["allocate", "--position-mm", "0.05", "--probability", "1.5"], r"probability must be in \(0, 1\)"),
        (["allocate", "--position-mm", "0.05", "--probability", "often"], "--probability must be a number"),
        (["allocate", "--position-mm", "0.05", "--cost", "/nonexistent.json"], "cannot read"),
        (["tolerance", "--dims", "L=abc"], "is not a number"),
        (["tolerance", "--dims", "Q=3"], "unknown dimension 'Q'"),
        (["tolerance", "--machine", "nope"], "unknown machine"),
    ],
)
def test_bad_input(args, message):
    with pytest.raises(SystemExit, match=message):
        cli.main(args)


def test_help_shows_examples():
    for cmd in ("tolerance", "allocate", "design-report"):
        r = run(cmd, "--help")
        assert "example:" in r.stdout and f"pkmsens {cmd}" in r.stdout


def test_design_report(tmp_path):
    out = tmp_path / "design"
    r = run(
        "design-report",
        "--machine",
        "linear_delta",
        "--position-mm",
        "0.05",
        "--probability",
        "0.99",
        "--out",
        str(out),
        "--quick",
    )
    assert "design report written" in r.stdout
    for f in ("index.html", "index.md", "cost.png", "contributions.png", "maps.png", "design.json"):
        assert (out / f).stat().st_size > 500, f
    data = json.loads((out / "design.json").read_text())
    m = pkmsens.LinearDelta()
    tol = pkmsens.Tolerances(values=[data["tolerances"][s] for s in pkmsens.RAW_PARAMETERS])
    P, _ = m.probability(np.array(data["active_poses"]), tol, position=0.05, orientation=None)
    np.testing.assert_allclose(P, 0.99, atol=1e-3)
    assert data["cost_ratio"] < 0.8 and data["check"]["holds"]
    assert data["maps"]["top, z = 250 mm"]["min"] >= 0.99 - 1e-6
    html = (out / "index.html").read_text()
    assert "Allocated tolerances" in html and "Monte Carlo check" in html and "maps.png" in html
