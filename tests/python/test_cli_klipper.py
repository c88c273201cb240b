"""`pkmsens calibrate --klipper printer.cfg --write-klipper DIR`: a simulated printer's printer.cfg
(DELTA_CALIBRATE-like heights and DELTA_ANALYZE-like distances in its SAVE_CONFIG block) in, the
absolute firmware values and the Klipper module out. What the real nozzle does after the owner
pasted the values and installed the module is computed here, with Klipper's kinematics written in
the test: the module's command q goes through the NEW values' carriage heights, the carriages sit
where the old endstops and the step counts put them, and the real machine moves the nozzle."""

from __future__ import annotations

import importlib.util
import json
import math

import numpy as np
import pytest

import pkmsens
from pkmsens import calibration_study, cli, klipper

CONFIG = """[printer]
kinematics: delta
delta_radius: 134.4
print_radius: 100
[stepper_a]
rotation_distance: 40
microsteps: 16
arm_length: 269.0
position_endstop: 295.0
[stepper_b]
rotation_distance: 40
microsteps: 16
[stepper_c]
rotation_distance: 40
microsteps: 16
[probe]
z_offset: 1.0
"""


def heights_for(values, q):
    """Klipper's carriage heights for the toolhead position q under the config values."""
    out = []
    for angle, arm in zip(values.angles, values.arm_lengths):
        tx, ty = (
            values.delta_radius * math.cos(math.radians(angle)),
            values.delta_radius * math.sin(math.radians(angle)),
        )
        out.append(q[2] + math.sqrt(arm**2 - (tx - q[0]) ** 2 - (ty - q[1]) ** 2))
    return np.array(out)


def endstops(values):
    return np.array(
        [e + math.sqrt(a**2 - values.delta_radius**2) for e, a in zip(values.position_endstops, values.arm_lengths)]
    )


@pytest.fixture(scope="module")
def printer_cfg(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli-klipper")
    plain = folder / "plain.cfg"
    plain.write_text(CONFIG)
    with pytest.warns(UserWarning):
        pr = klipper.load(plain)  # the nominal config (r_e, d defaulted)
    fw, m = pr.firmware, pr.machine
    sigma = calibration_study.printer_tolerances(m, lean_deg=0.4).sigma
    real = m.with_errors(pr.firmware_errors + np.random.default_rng(5).normal(size=60) * sigma)
    rng = np.random.default_rng(6)

    def probe(x, y):  # descend until the real nozzle is at the probe's trigger height (1 mm)
        z = 1.0
        for _ in range(8):
            z -= real.forward_kinematics(fw.inverse([x, y, z]))[2] - (1.0 + 0.005 * rng.normal())
        return fw.stable_positions(fw.inverse([x, y, z]))

    pts = [(0.0, 0.0)] + [
        (r * math.cos(a), r * math.sin(a)) for r in (35, 60, 85) for a in np.radians(np.arange(0, 360, 30) + 7)
    ]
    saved = ["#*# [delta_calibrate]"]
    for i, (x, y) in enumerate(pts):
        saved += ["#*# height%d = 1.0" % i, "#*# height%d_pos = %.3f,%.3f,%.3f" % (i, *probe(x, y))]
    for i, a in enumerate(np.radians(np.arange(0, 360, 30))):
        q1, q2 = [5 * math.cos(a), 5 * math.sin(a), 0.0], [70 * math.cos(a), 70 * math.sin(a), 0.0]
        s1, s2 = fw.stable_positions(fw.inverse(q1)), fw.stable_positions(fw.inverse(q2))
        p1, p2 = (real.forward_kinematics(fw.carriage_heights(st)) for st in (s1, s2))
        saved += ["#*# distance%d = %.4f" % (i, np.linalg.norm(p1 - p2) + 0.005 * rng.normal())]
        saved += ["#*# distance%d_pos1 = %.3f,%.3f,%.3f" % (i, *s1), "#*# distance%d_pos2 = %.3f,%.3f,%.3f" % (i, *s2)]
    cfg = folder / "printer.cfg"
    cfg.write_text(CONFIG + klipper.AUTOSAVE_HEADER + "\n".join(saved) + "\n")
    return {"cfg": cfg, "real": real, "old": fw, "folder": folder}


def test_calibrate_klipper_writes_values_and_a_module_that_corrects(printer_cfg, tmp_path, capsys):
    s = printer_cfg
    out = tmp_path / "module"
    argv = ["calibrate", "--klipper", str(s["cfg"]), "--dims", "r_e=30", "--dims", "d=50", "--prior", "printer"]
    argv += ["--sigma-height", "0.005", "--sigma-distance", "0.005", "--nuisance", "bed", "--json"]
    status = cli.main(argv + ["--write-klipper", str(out)])
    captured = capsys.readouterr()
    assert status in (0, 2), captured.err  # 2: the fit warns (it may, on 49 measurements)
    doc = json.loads(captured.out)  # strict JSON
    assert doc["converged"] and doc["machine"] == "linear_delta"
    assert "Klipper module written" in captured.err
    # the absolute values to paste, and the module written for them
    new = klipper.KlipperDelta.from_dict(doc["firmware"]["klipper"], s["old"].step_distances, 100.0)
    spec = importlib.util.spec_from_file_location("pkmsens_correction_cli", out / "pkmsens_correction.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    grid = mod.read_grid(str(out / "pkmsens_correction.json"))
    # the calibrated model, from the JSON's errors: where its compensation puts the real nozzle
    m = pkmsens.LinearDelta(**doc["dimensions"])
    calibrated = m.with_errors([doc["errors"][k] for k in pkmsens.RAW_PARAMETERS])
    rng = np.random.default_rng(7)
    r, th = 70 * np.sqrt(rng.random(30)), 2 * np.pi * rng.random(30)
    P = np.column_stack([r * np.cos(th), r * np.sin(th), 40 * rng.random(30)])
    b = doc["nuisance"]
    plane = b["bed_z0"] + math.tan(b["bed_tilt_x"]) * P[:, 1] - math.tan(b["bed_tilt_y"]) * P[:, 0]
    Q = P + np.column_stack([0 * plane, 0 * plane, plane])
    want = s["real"].forward_kinematics(calibrated.inverse_kinematics(Q))
    shift = endstops(new) - endstops(s["old"])  # the endstops do not move: the carriages sit lower by this
    got = np.array([s["real"].forward_kinematics(heights_for(new, grid.forward(list(p))) - shift) for p in P])
    assert np.abs(got - want).max() <= 0.005  # the 5 um
    # the module's start-up check compares Klipper's values with exactly the values printed
    saved = json.loads((out / "pkmsens_correction.json").read_text())["firmware"]
    np.testing.assert_allclose(saved["position_endstops"], new.position_endstops, rtol=0, atol=1e-9)
    np.testing.assert_allclose(saved["arm_lengths"], new.arm_lengths, rtol=0, atol=1e-9)
    assert saved["delta_radius"] == pytest.approx(new.delta_radius, abs=1e-9)


def test_klipper_options_refused_clearly(printer_cfg, tmp_path, capsys):
    s = printer_cfg
    with pytest.raises(SystemExit, match="--write-klipper needs --klipper"):
        cli.main(
            ["calibrate", "--machine", "linear_delta", "--measurements", "x.csv", "--write-klipper", str(tmp_path)]
        )
    with pytest.raises(SystemExit, match="allowed: r_e=MM"):
        cli.main(["calibrate", "--klipper", str(s["cfg"]), "--dims", "L=300"])
    with pytest.raises(SystemExit, match="not --machine orthoglide"):
        cli.main(["calibrate", "--klipper", str(s["cfg"]), "--machine", "orthoglide"])
    with pytest.raises(SystemExit, match="--klipper"):
        cli.main(["calibrate", "--klipper", str(tmp_path / "missing.cfg")])
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "elsewhere")
    with pytest.raises(SystemExit, match="link"):
        cli.main(["calibrate", "--klipper", str(s["cfg"]), "--write-klipper", str(link)])
    assert not (tmp_path / "elsewhere").exists()
