"""Fuzzing of the files a user gives the specification and synthesis commands (hardening): mutated
specification CSVs (`pkmsens.specification.read_specification`) and cost files (`allocate --cost`,
JSON and TOML) are parsed by whitelist: each either reads as a valid input or is refused with a
ValueError / SystemExit that says what is wrong, never another exception or a non-finite value."""

import math
import random

import numpy as np
import pytest

import pkmsens
from pkmsens.cli import tolerance as cli_tolerance
from pkmsens.specification import read_specification

SPEC_CASES = 150
COST_CASES = 150


def _mutate(text: str, rng: random.Random) -> str:
    kind = rng.randrange(6)
    lines = text.splitlines(True)
    if kind == 0 and lines:  # drop a line
        del lines[rng.randrange(len(lines))]
        return "".join(lines)
    if kind == 1 and lines:  # duplicate a line
        k = rng.randrange(len(lines))
        lines.insert(k, lines[k])
        return "".join(lines)
    if kind == 2:  # replace a number by something hostile
        tokens = ["nan", "inf", "-1", "1e999", "0x10", "1_0", "１", "", "  ", "1e-400", "None", "__import__('os')"]
        out = [rng.choice(tokens) if t.strip()[:1].isdigit() and rng.random() < 0.2 else t for t in text.split(",")]
        return ",".join(out)
    if kind == 3:  # flip bytes
        b = bytearray(text.encode())
        for _ in range(rng.randint(1, 5)):
            if b:
                b[rng.randrange(len(b))] = rng.randrange(256)
        return b.decode("utf-8", errors="replace")
    if kind == 4:  # truncate
        return text[: rng.randrange(len(text) + 1)]
    return text + rng.choice(["\n,,,\n", "\x00", "\ndL11,1,mm\n", '\n"unterminated'])


def test_mutated_specification_files_read_or_fail_clearly(tmp_path):
    m = pkmsens.Orthoglide()
    alloc = m.allocate_tolerances(
        position=0.3, probability=None, poses=np.array([m.Q2]), check_samples=200, groups="type"
    )
    valid = alloc.specification(rounding="R10", verify=False).to_csv()
    assert read_specification(_write(tmp_path / "ok.csv", valid), machine=m).values.shape == (60,)
    rng = random.Random(2026)
    outcomes = {"read": 0, "refused": 0}
    for k in range(SPEC_CASES):
        path = _write(tmp_path / f"s{k}.csv", _mutate(valid, rng))
        try:
            got = read_specification(path, machine=m)
        except ValueError as exc:
            assert str(exc).strip()
            outcomes["refused"] += 1
            continue
        assert got.values.shape == (60,) and all(math.isfinite(x) and x >= 0 for x in got.values)
        outcomes["read"] += 1
    assert outcomes["refused"] > 10 and outcomes["read"] > 10, outcomes


def _write(path, text):
    path.write_text(text, encoding="utf-8", errors="replace")
    return str(path)


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_mutated_cost_files_load_or_fail_clearly(tmp_path, suffix):
    valid = (
        '{"model": "power", "k": 2, "a": 0, "b": {"length": 1.0, "angle": 2.0}}'
        if suffix == ".json"
        else 'model = "power"\nk = 2\na = 0\n[b]\nlength = 1.0\nangle = 2.0\n'
    )
    assert cli_tolerance.load_cost(_write(tmp_path / f"ok{suffix}", valid))["model"] == "power"
    rng = random.Random(7 if suffix == ".json" else 8)
    refused = 0
    for k in range(COST_CASES):
        path = _write(tmp_path / f"c{k}{suffix}", _mutate(valid, rng))
        try:
            data = cli_tolerance.load_cost(path)
        except SystemExit as exc:
            assert str(exc).startswith("error: "), exc
            refused += 1
            continue
        assert isinstance(data, dict)
    assert refused > 10
