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
    """Probe heights are planned on the bed (z = 0) within the print radius, where a probe reaches."""
    assert (
        cli.main(
            ["plan-calibration", "--machine", "linear_delta", "--kind", "height", "--points", "30", "--grid", "11"]
        )
        == 0
    )
    text = capsys.readouterr().out
    d = pkmsens.LinearDelta()
    g = np.linspace(-115, 115, 11)
    X, Y = np.meshgrid(g, g, indexing="ij")
    keep = X**2 + Y**2 <= 115**2 * (1 + 1e-12)
    bed = np.column_stack([X[keep], Y[keep], np.zeros(keep.sum())])
    cand = d.with_errors(np.zeros(60)).measure("height", d.inverse_kinematics(bed))
    assert "O1 =" in text and f"base parameters ({d.identifiability(cand).rank})" in text
    rows = [line.split() for line in text.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 30
    pts = np.array([[float(c) for c in r[1:4]] for r in rows])
    np.testing.assert_allclose(pts[:, 2], 0, atol=1e-9)
    assert np.all(np.hypot(pts[:, 0], pts[:, 1]) <= 115 + 1e-6)
    with pytest.raises(SystemExit, match="k"):
        cli.main(["plan-calibration", "--machine", "linear_delta", "--kind", "height", "--points", "30", "--grid", "6"])
    assert (
        cli.main(
            [
                "plan-calibration",
                "--machine",
                "linear_delta",
                "--kind",
                "height",
                "--points",
                "25",
                "--grid",
                "9",
                "--print-radius",
                "80",
                "--bed-z",
                "0.5",
            ]
        )
        == 0
    )
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip()[:1].isdigit()]
    pts = np.array([[float(c) for c in r[1:4]] for r in rows])
    np.testing.assert_allclose(pts[:, 2], 0.5, atol=1e-9)
    assert np.all(np.hypot(pts[:, 0], pts[:, 1]) <= 80 + 1e-6)


def test_plan_bounds_the_grid():
    for n in ("2000", "1", "31"):
        with pytest.raises(SystemExit, match=r"--grid must be in \[2, 30\]"):
            cli.main(["plan-calibration", "--machine", "linear_delta", "--grid", n])
    with pytest.raises(SystemExit, match="print-radius"):
        cli.main(["plan-calibration", "--machine", "linear_delta", "--kind", "height", "--print-radius", "500"])


def test_plan_distances_on_a_printed_object_given_data(tmp_path, capsys):
    from pkmsens import calibration_study as cs

    d = pkmsens.LinearDelta()
    given = d.with_errors(np.zeros(60)).measure("height", d.inverse_kinematics(cs.probe_points(1)), noise=0.01)
    path = tmp_path / "given.csv"
    given.save_csv(path)
    args = ["plan-calibration", "--machine", "linear_delta", "--kind", "distance", "--points", "6", "--grid", "5"]
    assert cli.main([*args, "--given", str(path), "--print-radius", "60", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    a, b = np.array(plan["points_a_mm" if "points_a_mm" in plan else "points_mm"]), np.array(plan["points_b_mm"])
    assert a.shape == b.shape == (6, 3)
    np.testing.assert_allclose(a[:, 2], 5.0, atol=1e-9)
    assert np.all(np.linalg.norm(a - b, axis=1) >= 15 - 1e-9)
    # Given the 7 heights, the distances add what heights cannot see: the design beats the
    # first 6 candidates (checked through the identifiability of the combined data).
    chosen = pkmsens.Measurements.distances(
        d.inverse_kinematics(a), d.inverse_kinematics(b), np.linalg.norm(a - b, axis=1), 1.0
    )
    assert d.identifiability(given + chosen).rank > d.identifiability(given).rank


def _klipper_csv(tmp_path, sigma=0.01, seed=2):
    from pkmsens import calibration_study as cs
    from pkmsens import priors

    d = pkmsens.LinearDelta()
    real = d.with_errors(np.random.default_rng(seed).normal(size=60) * priors.delta_printer().sigma)
    meas = cs.klipper_measurements(d, real, seed=seed, noise=0.01)
    meas = pkmsens.Measurements(
        meas.kind, meas.rho, meas.rho_b, meas.value, np.full(len(meas), sigma), meas.sigma_angle
    )
    path = tmp_path / "k.csv"
    meas.save_csv(path)
    return d, meas, path


def test_calibrate_for_owners(tmp_path, capsys):
    d, meas, path = _klipper_csv(tmp_path)
    base = ["calibrate", "--machine", "linear_delta", "--measurements", str(path)]
    # No prior: the estimates are not identifiable: refused with what to add.
    assert cli.main(base) == 1
    err = capsys.readouterr()
    assert "--prior printer" in err.err and "plan-calibration" in err.err and "drho" not in err.out
    assert cli.main([*base, "--prior", "printer", "--position-endstop", "296.1"]) == 0
    text = capsys.readouterr().out
    from pkmsens import firmware, priors

    fit = d.identify(meas, prior=priors.delta_printer())
    fw = fit.firmware(current=firmware.FirmwareConfig.nominal(d, position_endstop=296.1))
    assert f"position_endstop: {fw.config.position_endstops[0]:.4f}" in text
    assert "M665 L" in text and "M666 X" in text and "tower A leans" in text
    # A prior file, a height sigma and dimensions, in one JSON run checked against the library.
    f = tmp_path / "p.csv"
    f.write_text("parameter,sigma\nlength,0.1\nangle,0.1\ndrho,0.3\n")
    args = [*base, "--prior", str(f), "--sigma-height", "0.02", "--dims", "L=270", "--dims", "R_a=165", "--json"]
    assert cli.main(args) == 0
    data = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert data["converged"] is True and data["warnings"] == [] and data["dimensions"]["L"] == 270.0
    assert data["firmware"]["marlin"].startswith("M665")
    sig = np.where(meas.kind == 2, 0.02, 0.01)
    ref = pkmsens.LinearDelta(L=270, R_a=165).identify(
        pkmsens.Measurements(meas.kind, meas.rho, meas.rho_b, meas.value, sig, meas.sigma_angle), prior=priors.load(f)
    )
    assert data["errors"]["drho1"] == pytest.approx(ref.errors[pkmsens.RAW_PARAMETERS.index("drho1")])
    assert cli.main([*base, "--prior", "auto", "--json"]) == 0
    assert "auto (scale" in json.loads(capsys.readouterr().out)["prior"]
    for bad, msg in (("Q=3", "unknown dimension 'Q'"), ("L=abc", "not a number"), ("L=-1", "> 0"), ("L", "NAME=VALUE")):
        with pytest.raises(SystemExit, match=msg):
            cli.main([*base, "--dims", bad])
    with pytest.raises(SystemExit, match="not both"):
        cli.main([*base, "--prior", "printer", "--prior-length-mm", "0.1", "--prior-angle-deg", "0.1"])
    with pytest.raises(SystemExit, match="prior file"):
        cli.main([*base, "--prior", str(tmp_path / "nope.toml")])
    with pytest.raises(SystemExit, match="sigma-height"):
        cli.main([*base, "--sigma-height", "0"])


def test_calibrate_reports_bad_fits_with_a_nonzero_exit(tmp_path, capsys):
    # Issue 26 H6: poses in degrees: a non-zero exit and strict JSON.
    m = pkmsens.Orthoglide()
    good = m.with_errors(np.zeros(60)).measure(
        "pose", m.inverse_kinematics(m.calibration_grid(3)), noise=0.005, noise_angle=1e-5, seed=1
    )
    bad = pkmsens.Measurements.poses(good.rho, good.value[:, :3], np.rad2deg(good.value[:, 3:] + 0.01), 0.005, 1e-5)
    path = tmp_path / "deg.csv"
    bad.save_csv(path)
    assert cli.main(["calibrate", "--machine", "orthoglide", "--measurements", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    data = json.loads(captured.out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert data["warnings"] and "units" in data["warnings"][0]
    assert "warning:" in captured.err
    # sigma = 1e-300 in the file: refused with what is allowed (no inf in the output).
    tiny = pkmsens.Measurements(
        good.kind, good.rho, good.rho_b, good.value, np.full(len(good), 1e-300), good.sigma_angle
    )
    tiny.save_csv(path)
    with pytest.raises(SystemExit, match="sigmas must be in"):
        cli.main(["calibrate", "--machine", "orthoglide", "--measurements", str(path), "--json"])


def test_calibrate_out_existing_file_fails_before_the_fit(tmp_path, monkeypatch):
    target = tmp_path / "taken"
    target.write_text("x")

    def boom(*a, **k):
        raise AssertionError("the fit ran")

    monkeypatch.setattr(pkmsens.Machine, "identify", boom)
    with pytest.raises(SystemExit, match="exists and is not a folder"):
        cli.main(
            ["calibrate", "--machine", "linear_delta", "--measurements", str(tmp_path / "m.csv"), "--out", str(target)]
        )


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


def test_calibrate_out_policy(tmp_path, capsys):
    """calibrate --out under the output policy (pkmsens._files): no write through a link, a file
    pkmsens did not write is refused (or moved aside with --force), its own files are replaced."""
    d = pkmsens.LinearDelta()
    meas = d.with_errors(np.zeros(60)).measure(
        "position", d.inverse_kinematics(d.calibration_grid(4)), noise=0.005, seed=1
    )
    path = tmp_path / "m.csv"
    meas.save_csv(path)
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    victim.write_text("victim")
    (out / "calibration.json").symlink_to(victim)
    argv = ["calibrate", "--machine", "linear_delta", "--measurements", str(path), "--out", str(out)]
    for force in ([], ["--force"]):
        with pytest.raises(SystemExit, match="symbolic link"):
            cli.main(argv + force)
    assert victim.read_text() == "victim"
    (out / "calibration.json").unlink()
    (out / "errors.csv").write_text("mine")
    with pytest.raises(SystemExit, match="errors.csv exists and was not written by pkmsens"):
        cli.main(argv)
    assert cli.main(argv + ["--force"]) == 0 and "aside" in capsys.readouterr().err
    assert [p.read_text() for p in out.glob("errors.csv.old-*")] == ["mine"]
    assert cli.main(argv) == 0  # its own files: replaced
    row = (out / "errors.csv").read_text().splitlines()[1]
    assert len(row.split(",")) == 60
