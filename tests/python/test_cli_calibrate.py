"""pkmsens calibrate, plan-calibration and calibration-study (in-process through cli.main)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pkmsens
from pkmsens import cli


def test_calibrate_prints_errors_combinations_and_firmware(tmp_path, capsys):
    d = pkmsens.LinearDelta()
    rng = np.random.default_rng(0)
    e = rng.normal(size=60) * pkmsens.Tolerances(length=0.1, angle=np.deg2rad(0.05)).sigma
    rho = d.inverse_kinematics(d.calibration_grid(5))
    meas = d.with_errors(e).measure("position", rho, noise=0.005, seed=1)
    path = tmp_path / "m.csv"
    meas.save_csv(path)
    out = tmp_path / "out"
    assert cli.main(["calibrate", "--machine", "linear_delta", "--measurements", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "drho1" in text and "cannot be separated" in text and "[stepper_a]" in text and "delta_radius" in text
    saved = json.loads((out / "calibration.json").read_text())
    fit = d.identify(meas)
    assert saved["errors"]["drho1"] == pytest.approx(fit.errors[pkmsens.RAW_PARAMETERS.index("drho1")])
    assert (
        cli.main(
            [
                "calibrate",
                "--machine",
                "linear_delta",
                "--measurements",
                str(path),
                "--prior-length-mm",
                "0.1",
                "--prior-angle-deg",
                "0.05",
            ]
        )
        == 0
    )
    assert "MAP" in capsys.readouterr().out


def test_calibrate_bad_input(tmp_path):
    with pytest.raises(SystemExit, match="measurements"):
        cli.main(["calibrate", "--machine", "orthoglide", "--measurements", str(tmp_path / "missing.csv")])
    with pytest.raises(SystemExit, match="unknown machine"):
        cli.main(["calibrate", "--machine", "nope", "--measurements", "x.csv"])
    path = tmp_path / "m.csv"
    pkmsens.Measurements.positions(np.full((1, 3), 100.0), np.zeros((1, 3)), 0.01).save_csv(path)
    with pytest.raises(SystemExit, match="rows"):
        cli.main(["calibrate", "--machine", "orthoglide", "--measurements", str(path)])
    with pytest.raises(SystemExit, match="both"):
        cli.main(["calibrate", "--machine", "orthoglide", "--measurements", str(path), "--prior-length-mm", "0.1"])


def test_plan_calibration(capsys):
    assert (
        cli.main(["plan-calibration", "--machine", "linear_delta", "--kind", "height", "--points", "30", "--grid", "6"])
        == 0
    )
    text = capsys.readouterr().out
    d = pkmsens.LinearDelta()
    cand = d.with_errors(np.zeros(60)).measure("height", d.inverse_kinematics(d.calibration_grid(6)))
    assert "O1 =" in text and f"base parameters ({d.identifiability(cand).rank})" in text
    rows = [line for line in text.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 30
    with pytest.raises(SystemExit, match="k"):
        cli.main(["plan-calibration", "--machine", "linear_delta", "--kind", "height", "--points", "3", "--grid", "6"])


def test_calibration_study_report(tmp_path, capsys):
    out = tmp_path / "rep"
    assert cli.main(["calibration-study", "--out", str(out), "--quick"]) == 0
    assert "ratio" in capsys.readouterr().out
    for f in (
        "calibration.html",
        "calibration.md",
        "calib_orthoglide.png",
        "calib_printer_maps.png",
        "calib_printer.csv",
        "calibration.json",
    ):
        assert (out / f).is_file(), f
    summary = json.loads((out / "calibration.json").read_text())
    assert summary["printer_ratio"] < 0.6
    assert summary["orthoglide_rms_after_mm"] < 0.2 * summary["orthoglide_rms_before_mm"]
    assert summary["orthoglide_orientation_after_rad"] == pytest.approx(
        summary["orthoglide_orientation_before_rad"], rel=0.2
    )


def test_json_output(tmp_path, capsys):
    m = pkmsens.Orthoglide()
    meas = m.with_errors(np.zeros(60)).measure("position", m.inverse_kinematics(m.calibration_grid(4)), noise=0.005)
    path = tmp_path / "m.csv"
    meas.save_csv(path)
    assert cli.main(["calibrate", "--machine", "orthoglide", "--measurements", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    fit = m.identify(meas)
    assert data["rank"] == fit.identifiability.rank and data["errors"]["drho1"] == pytest.approx(fit.errors[3])
    assert cli.main(["plan-calibration", "--machine", "orthoglide", "--points", "12", "--grid", "4", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert len(plan["indices"]) == 12 and plan["observability"]["O1"] > 0
