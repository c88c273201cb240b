"""The shared parser layer of the command line (pkmsens.cli.common): negative numbers on every
command, --machine and --dims on every command that takes a machine, '-' for standard input, the
units warning in degrees, bash completion and the top-level help (in-process through cli.main)."""

from __future__ import annotations

import argparse
import io
import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

import pkmsens
from pkmsens import cli
from pkmsens.cli import common as cli_common


def subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def value_options(parser):
    """(option, action) of the options that take one value and have no choices."""
    for action in parser._actions:
        if action.option_strings and action.nargs is None and not action.choices and action.dest != "help":
            yield action.option_strings[-1], action


def required_args(parser) -> list[str]:
    out = []
    for action in parser._actions:
        if action.option_strings and action.required:
            out += [action.option_strings[-1], "1"]
    return out


def test_every_option_of_every_command_takes_a_negative_number():
    commands = subparsers()
    seen = 0
    for name, parser in commands.items():
        if name == "completion":
            continue
        for option, action in value_options(parser):
            value = "-7" if action.type in (int, float) else "-73.21,-73.21,-73.21"
            args = cli.build_parser().parse_args([name, *required_args(parser), option, value])
            got = getattr(args, action.dest)
            want = action.type(value) if action.type in (int, float) else value
            assert got in (want, [want]), (name, option, got)
            seen += 1
    assert seen > 60  # every command's options, not a few


def test_sensitivity_at_a_negative_pose_with_dims(capsys):
    p = np.array([-73.21, -73.21, -73.21])
    assert cli.main(["sensitivity", "--pose", "-73.21,-73.21,-73.21", "--dims", "L=300", "--dims", "d=70"]) == 0
    text = capsys.readouterr().out
    m = pkmsens.Orthoglide(L=300, d=70)
    assert text.startswith(f"{m!r} at p = (-73.21, -73.21, -73.21) mm")
    mu = m.mu(p)
    row = next(line for line in text.splitlines() if line.startswith("mu "))
    np.testing.assert_allclose([float(x) for x in row.split()[1:]], mu, rtol=1e-4, atol=1e-4)


def test_every_machine_command_has_machine_dims_and_machine_file():
    takes_machine = {n for n, p in subparsers().items() if "--machine" in p._option_string_actions}
    assert takes_machine == {
        "sensitivity",
        "tolerance",
        "allocate",
        "design-report",
        "calibrate",
        "plan-calibration",
    }
    for name in takes_machine:
        parser = subparsers()[name]
        assert {"--dims", "--machine-file"} <= set(parser._option_string_actions), name
        dims = parser._option_string_actions["--dims"]
        assert dims.default is None and isinstance(dims, argparse._AppendAction), name
        assert f"default {cli_common.DEFAULT_MACHINE}" in parser._option_string_actions["--machine"].help


@pytest.mark.parametrize(
    "dims, message",
    [
        ("Q=3", "unknown dimension 'Q' of orthoglide; allowed: L, d, r, a"),
        ("L=abc", "'abc' is not a number"),
        ("L=-1", "> 0"),
        ("L=inf", "> 0"),
        ("L=nan", "> 0"),
        ("L", "expected NAME=VALUE"),
        ("L=1=2", "expected NAME=VALUE"),
        ("L=300,L=301", "given twice"),
        ("__import__('os')=1", "expected NAME=VALUE"),
    ],
)
def test_dims_whitelist_on_sensitivity(dims, message):
    with pytest.raises(SystemExit, match=message.replace("(", r"\(").replace(")", r"\)")):
        cli.main(["sensitivity", "--dims", dims])


def test_dims_commas_and_repetition_agree(capsys):
    assert cli.main(["tolerance", "--dims", "L=320,d=70", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert cli.main(["tolerance", "--dims", "L=320", "--dims", "d=70", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a == b and a["dimensions"]["L"] == 320.0 and a["dimensions"]["d"] == 70.0
    m = pkmsens.Orthoglide(L=320, d=70)
    tol = pkmsens.Tolerances(length=0.05, angle=math.radians(0.03))
    assert a["worst_case"]["position"] == pytest.approx(m.worst_case(m.points["Q1"], tol).position, rel=1e-12)


def stdin(monkeypatch, text: str) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text.encode())))


def test_dash_reads_standard_input(tmp_path, capsys, monkeypatch):
    m = pkmsens.Orthoglide()
    rho = m.inverse_kinematics(m.calibration_grid(3))
    path = tmp_path / "m.csv"
    m.with_errors(np.zeros(60)).measure("position", rho, noise=0.005, seed=1).save_csv(path)
    assert cli.main(["calibrate", "--measurements", str(path), "--json"]) == 0
    from_file = json.loads(capsys.readouterr().out)
    stdin(monkeypatch, path.read_text())
    assert cli.main(["calibrate", "--measurements", "-", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == from_file
    # A bad input read from standard input: the reader's own check, naming <stdin>.
    stdin(monkeypatch, "kind,nonsense\n")
    with pytest.raises(SystemExit, match=r"--measurements: <stdin>") as exc:
        cli.main(["calibrate", "--measurements", "-"])
    assert "pkmsens-stdin" not in str(exc.value)
    stdin(monkeypatch, '{"model": "reciprocal"}')
    with pytest.raises(SystemExit, match="only one option can read standard input"):
        cli.main(["allocate", "--position-mm", "0.1", "--cost", "-", "--bounds", "-"])


def test_dash_picks_the_format_of_files_told_by_their_suffix(tmp_path):
    # --cost / --bounds: JSON or TOML; --prior: TOML or CSV; --given: CSV or a printer.cfg
    assert cli_common._suffix("json-or-toml", b' {"model": "reciprocal"}') == ".json"
    assert cli_common._suffix("json-or-toml", b'# cost\nmodel = "reciprocal"\n') == ".toml"
    assert cli_common._suffix("toml-or-csv", b'units = "mm and deg"\n') == ".toml"
    assert cli_common._suffix("toml-or-csv", b"parameter,sigma\nlength,0.1\n") == ".csv"
    assert cli_common._suffix("csv-or-cfg", b"[printer]\nkinematics: delta\n") == ".cfg"
    assert cli_common._suffix("csv-or-cfg", b"kind,rho1_mm\n") == ".csv"


def test_tolerance_spec_from_standard_input(capsys, monkeypatch):
    rows = [
        f"{lab},{0.03 if lab.startswith('dth') else 0.05},{'deg' if lab.startswith('dth') else 'mm'}"
        for lab in pkmsens.RAW_PARAMETERS
    ]
    stdin(monkeypatch, "label,tolerance,unit\n" + "\n".join(rows) + "\n")
    assert cli.main(["tolerance", "--spec", "-", "--position-mm", "0.3", "--grid", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances(length=0.05, angle=math.radians(0.03))
    grid = m.workspace_grid(2)
    p = m.probability(grid, tol, position=0.3)[0]
    assert doc["min_closed_form"]["position"] == pytest.approx(float(np.min(p)), rel=1e-9)


def test_units_warning_is_said_in_degrees(tmp_path, capsys):
    m = pkmsens.Orthoglide()
    rho = m.inverse_kinematics(m.calibration_grid(3))
    path = tmp_path / "m.csv"
    m.with_errors(np.zeros(60)).measure("position", rho, noise=0.005, seed=1).save_csv(path)
    argv = ["calibrate", "--measurements", str(path), "--prior-length-mm", "0.1", "--prior-angle-deg", "10"]
    assert cli.main([*argv, "--json"]) == 0
    err = capsys.readouterr().err
    assert "warning: --prior-angle-deg 10 deg is an unusually large angle (above 5.73 deg)" in err
    assert "rad" not in err and "deg2rad" not in err and "UnitsWarning" not in err
    assert cli.main(["tolerance", "--angle-deg", "10"]) == 0
    err = capsys.readouterr().err
    assert "--angle-deg 10 deg" in err and "rad" not in err


def test_machine_default_is_the_same_everywhere(capsys):
    assert cli.main(["plan-calibration", "--grid", "3", "--points", "10", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["machine"] == cli_common.DEFAULT_MACHINE
    for name in ("sensitivity", "tolerance", "allocate", "design-report", "plan-calibration", "calibrate"):
        parser = subparsers()[name]
        args = cli.build_parser().parse_args([name, *required_args(parser)])
        cli_common.resolve_machine(args)
        assert args.machine == cli_common.DEFAULT_MACHINE, name
    args = cli.build_parser().parse_args(["calibrate", "--klipper", "printer.cfg"])
    cli_common.resolve_machine(args)
    assert args.machine is None  # the printer.cfg gives the machine


def test_top_level_help_lists_every_command_in_plain_text(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for name in subparsers():
        assert f"\n    {name}" in text, name
    assert "``" not in text and "`" not in text and ":ref:" not in text and ".. " not in text


def complete(script: str, *words: str) -> list[str]:
    bash = shutil.which("bash")
    run = (
        f"{script}\nCOMP_WORDS=({' '.join(repr(w) for w in words)}); COMP_CWORD={len(words) - 1}; "
        "_pkmsens_complete; printf '%s\\n' \"${COMPREPLY[@]}\""
    )
    out = subprocess.run([bash, "--norc", "-c", run], capture_output=True, text=True, timeout=30, check=True).stdout
    return [w for w in out.splitlines() if w]


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_bash_completion(capsys, tmp_path, monkeypatch):
    assert cli.main(["completion", "bash"]) == 0
    script = capsys.readouterr().out
    monkeypatch.chdir(tmp_path)
    (tmp_path / "meas.csv").write_text("")
    assert set(subparsers()) <= set(complete(script, "pkmsens", ""))
    assert complete(script, "pkmsens", "tol") == ["tolerance"]
    assert complete(script, "pkmsens", "plan") == ["plan-calibration"]
    assert complete(script, "pkmsens", "tolerance", "--dis") == ["--distribution"]
    assert complete(script, "pkmsens", "tolerance", "--distribution", "") == ["normal", "uniform", "truncnormal"]
    assert complete(script, "pkmsens", "sensitivity", "--machine", "lin") == ["linear_delta"]
    assert complete(script, "pkmsens", "calibrate", "--measurements", "me") == ["meas.csv"]
    assert complete(script, "pkmsens", "completion", "") == ["--help", "bash"]
    assert "--dims" in complete(script, "pkmsens", "sensitivity", "--")
    assert complete(script, "pkmsens", "--ver") == ["--version"]
    with pytest.raises(SystemExit):
        cli.main(["completion", "zsh"])
