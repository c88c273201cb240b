import subprocess
import sys

import pytest

from pkmsens import cli


def run(*args):
    return subprocess.run([sys.executable, "-m", "pkmsens", *args], capture_output=True, text=True, timeout=300)


def test_sensitivity_q2_prints_labelled_tables():
    out = run("sensitivity", "--pose", "Q2")
    assert out.returncode == 0, out.stderr
    for label in ("a1", "rho1", "L1", "r3", "dthAy", "dgy", "mu", "nu", "1.8370", "2.0309"):
        assert label in out.stdout


def test_sensitivity_custom_pose_and_errors():
    out = run("sensitivity", "--pose", "10,20,30")
    assert out.returncode == 0 and "p = (10, 20, 30)" in out.stdout
    bad = run("sensitivity", "--pose", "1,2")
    assert bad.returncode != 0 and "--pose" in bad.stderr
    far = run("sensitivity", "--pose", "900,0,0")
    assert far.returncode != 0 and "unreachable" in far.stderr


def test_machines_lists_orthoglide():
    out = run("machines")
    assert out.returncode == 0 and "orthoglide" in out.stdout and "Q2" in out.stdout


def test_help_of_every_command():
    for cmd in ("sensitivity", "machines", "reproduce"):
        with pytest.raises(SystemExit) as exc:
            cli.main([cmd, "--help"])
        assert exc.value.code == 0
