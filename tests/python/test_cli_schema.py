"""The --json output of every command against its documented JSON Schema (pkmsens/schemas/
COMMAND.json, docs/cli.md#json-output), checked by a validator of the subset of draft 2020-12 the
schemas use (written here; the jsonschema package, when installed, checks the schemas and the
documents too), and a few of the numbers against the library."""

from __future__ import annotations

import argparse
import json
import math
import os

import numpy as np
import pytest

import pkmsens
from pkmsens import cli
from pkmsens.cli import common as cli_common

# ---- a validator of the subset of JSON Schema (draft 2020-12) the schemas use --------------------
KEYWORDS = {
    "$schema",
    "$id",
    "$defs",
    "$ref",
    "title",
    "description",
    "type",
    "const",
    "enum",
    "anyOf",
    "properties",
    "required",
    "additionalProperties",
    "items",
    "minItems",
    "maxItems",
}
TYPES = {
    "object": lambda x: isinstance(x, dict),
    "array": lambda x: isinstance(x, list),
    "string": lambda x: isinstance(x, str),
    "boolean": lambda x: isinstance(x, bool),
    "integer": lambda x: isinstance(x, int) and not isinstance(x, bool),
    "number": lambda x: isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x),
    "null": lambda x: x is None,
}


def errors(doc, schema, root=None, where="$") -> list[str]:
    """The places where doc breaks schema (empty: valid)."""
    root = schema if root is None else root
    unknown = set(schema) - KEYWORDS
    assert not unknown, f"{where}: keywords outside the validated subset: {unknown}"
    if "$ref" in schema:
        ref = schema["$ref"]
        assert ref.startswith("#/$defs/"), ref
        return errors(doc, root["$defs"][ref[len("#/$defs/") :]], root, where)
    out = []
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(TYPES[t](doc) for t in types):
            return [f"{where}: {type(doc).__name__} {str(doc)[:40]!r} is not {' or '.join(types)}"]
    if "const" in schema and doc != schema["const"]:
        out.append(f"{where}: {doc!r} is not {schema['const']!r}")
    if "enum" in schema and doc not in schema["enum"]:
        out.append(f"{where}: {doc!r} is not one of {schema['enum']}")
    if "anyOf" in schema:
        tries = [errors(doc, s, root, where) for s in schema["anyOf"]]
        if all(tries):
            out.append(f"{where}: matches none of anyOf: " + " | ".join(t[0] for t in tries))
    if isinstance(doc, dict):
        props = schema.get("properties", {})
        for key in schema.get("required", ()):
            if key not in doc:
                out.append(f"{where}: missing {key!r}")
        extra = schema.get("additionalProperties", True)
        for key, value in doc.items():
            if key in props:
                out += errors(value, props[key], root, f"{where}.{key}")
            elif extra is False:
                out.append(f"{where}: key {key!r} is not in the schema")
            elif isinstance(extra, dict):
                out += errors(value, extra, root, f"{where}.{key}")
    if isinstance(doc, list):
        if "minItems" in schema and len(doc) < schema["minItems"]:
            out.append(f"{where}: {len(doc)} items, fewer than {schema['minItems']}")
        if "maxItems" in schema and len(doc) > schema["maxItems"]:
            out.append(f"{where}: {len(doc)} items, more than {schema['maxItems']}")
        if "items" in schema:
            for i, x in enumerate(doc):
                out += errors(x, schema["items"], root, f"{where}[{i}]")
    return out


def load_schema(command: str) -> dict:
    with open(cli_common.schema_path(command), encoding="utf-8") as f:
        return json.load(f)


def json_commands() -> list[str]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sorted(name for name, p in sub.choices.items() if "--json" in p._option_string_actions)


def run_json(capsys, argv: list[str]):
    status = cli.main(argv)
    out = capsys.readouterr().out
    doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    return status, doc


def check(command: str, doc) -> None:
    schema = load_schema(command)
    bad = errors(doc, schema)
    assert not bad, f"pkmsens {command} --json breaks {command}.json:\n" + "\n".join(bad[:20])
    try:
        import jsonschema
    except ImportError:
        return
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(doc, schema, cls=jsonschema.Draft202012Validator)


# ---- the validator can fail --------------------------------------------------------------------
def test_the_validator_finds_what_breaks_a_schema():
    schema = load_schema("sensitivity")
    good = {
        "machine": "orthoglide",
        "dimensions": {"L": 1.0},
        "pose": [0, 0, 0.5],
        "velocity_transmission_factors": [1, 1, 1],
        "linkage_sensitivity": {"rows": ["a"] * 3, "columns": ["c"] * 18, "values": [[0.0] * 18] * 3},
        "mu": {"labels": ["m"] * 11, "values": [None] * 11},
        "nu": {"labels": ["n"] * 6, "values": [1.0] * 6},
        "units": {"length": "mm", "angle": "rad", "probability": "1", "pose": "mm"},
    }
    assert errors(good, schema) == []
    for change, expect in (
        (lambda d: d.pop("pose"), "missing 'pose'"),
        (lambda d: d.update(extra=1), "key 'extra' is not in the schema"),
        (lambda d: d.update(pose=[0, 0]), "fewer than 3"),
        (lambda d: d.update(pose=[0, 0, "1"]), "is not number"),
        (lambda d: d.update(machine=True), "is not string"),
        (lambda d: d["units"].update(angle="deg"), "is not 'rad'"),
        (lambda d: d["units"].update(pose=1), "is not string"),
        (lambda d: d["dimensions"].update(d=None), "is not number"),
        (lambda d: d["nu"].update(values=[1.0] * 7), "more than 6"),
    ):
        doc = json.loads(json.dumps(good))
        change(doc)
        assert any(expect in e for e in errors(doc, schema)), (expect, errors(doc, schema))
    assert errors(True, {"type": "integer"}) and errors(1.5, {"type": "integer"}) and not errors(2, {"type": "number"})
    assert errors("x", {"anyOf": [{"type": "null"}, {"type": "number"}]})


def test_every_command_with_json_has_a_schema_and_every_schema_a_command():
    files = sorted(f[:-5] for f in os.listdir(os.path.dirname(cli_common.schema_path("x"))) if f.endswith(".json"))
    assert files == json_commands()
    for command in files:
        schema = load_schema(command)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        assert command in schema["title"] and schema.get("description")


# ---- every command's actual output ----------------------------------------------------------------
def test_sensitivity_json_matches_schema_and_library(capsys):
    p = np.array([-73.21, -73.21, -73.21])
    status, doc = run_json(capsys, ["sensitivity", "--pose", "-73.21,-73.21,-73.21", "--dims", "L=250", "--json"])
    assert status == 0
    check("sensitivity", doc)
    m = pkmsens.Orthoglide(L=250)
    assert doc["dimensions"]["L"] == 250.0 and doc["pose"] == p.tolist()
    np.testing.assert_allclose(doc["linkage_sensitivity"]["values"], m.linkage_sensitivity(p), rtol=1e-14, atol=0)
    # mu_k: the largest position change per unit error of parameter k (the norm of C's columns
    # summed over the legs is no such bound; the library's own mu is what the table prints).
    np.testing.assert_allclose(doc["mu"]["values"], m.mu(p), rtol=1e-14)
    assert doc["units"]["length"] == "mm" and doc["units"]["angle"] == "rad"


def test_machines_json_matches_schema(capsys):
    status, doc = run_json(capsys, ["machines", "--json"])
    assert status == 0
    check("machines", doc)
    assert {d["name"] for d in doc} == set(cli_common.machine_names())


def test_tolerance_json_matches_schema(capsys, tmp_path):
    argv = ["tolerance", "--pose", "-73.21,-73.21,-73.21", "--position-mm", "0.3", "--orientation-deg", "0.25"]
    status, doc = run_json(capsys, [*argv, "--json"])
    assert status == 0
    check("tolerance", doc)
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances(length=0.05, angle=math.radians(0.03))
    assert doc["worst_case"]["position"] == pytest.approx(m.worst_case(np.array([-73.21] * 3), tol).position)
    status, doc = run_json(capsys, ["tolerance", "--json"])  # no thresholds: nulls
    check("tolerance", doc)
    assert doc["probability"]["position"] is None
    # --spec: a full specification (every raw parameter): the other document of the schema.
    spec = tmp_path / "spec.csv"
    rows = [
        f"{lab},{0.03 if lab.startswith('dth') else 0.05},{'deg' if lab.startswith('dth') else 'mm'}"
        for lab in pkmsens.RAW_PARAMETERS
    ]
    spec.write_text("label,tolerance,unit\n" + "\n".join(rows) + "\n")
    status, doc = run_json(capsys, ["tolerance", "--spec", str(spec), "--position-mm", "0.3", "--grid", "3", "--json"])
    check("tolerance", doc)
    assert errors(doc, {"$ref": "#/$defs/spec_check"}, load_schema("tolerance")) == []
    assert errors(doc, {"$ref": "#/$defs/analysis"}, load_schema("tolerance")) != []


def test_allocate_json_matches_schema(capsys):
    status, doc = run_json(capsys, ["allocate", "--position-mm", "0.1", "--grid", "2", "--json"])
    assert status == 0
    check("allocate", doc)
    # the allocated group tolerance is the one of each of its members
    for group in doc["groups"].values():
        assert all(doc["tolerances"][k] == group["tolerance"] for k in group["members"])


def test_calibration_json_matches_schema(capsys, tmp_path):
    m = pkmsens.Orthoglide()
    rho = m.inverse_kinematics(m.calibration_grid(3))
    path = tmp_path / "m.csv"
    m.with_errors(np.zeros(60)).measure("position", rho, noise=0.005, seed=1).save_csv(path)
    status, doc = run_json(capsys, ["calibrate", "--measurements", str(path), "--json"])
    assert status == 0
    check("calibrate", doc)
    assert doc["machine"] == "orthoglide"  # the default machine, as on every command
    status, doc = run_json(capsys, ["plan-calibration", "--grid", "3", "--points", "10", "--json"])
    assert status == 0
    check("plan-calibration", doc)
    np.testing.assert_allclose(doc["rho_mm"], m.inverse_kinematics(np.array(doc["points_mm"])), atol=1e-9)


def test_compare_stiffness_json_matches_schema(capsys):
    """compare --wrench/--stiffness-n-per-mm: the elastic criteria in the JSON (its schema), the
    largest deflection that of the library's compare with the same load."""
    argv = ["compare", "orthoglide", "linear_delta", "--grid", "2", "--gap-samples", "2", "--no-synthesis"]
    status, doc = run_json(capsys, [*argv, "--wrench", "0,0,-50", "--stiffness-n-per-mm", "100", "--json"])
    assert status == 0
    check("compare", doc)
    c = pkmsens.compare(
        ["orthoglide", "linear_delta"],
        grid=2,
        gap_samples=2,
        synthesis=False,
        wrench=[0, 0, -50.0, 0, 0, 0],
        requirement={"position": 0.3, "orientation": np.radians(0.25), "probability": 0.99, "stiffness": 100.0},
    )
    assert doc["elastic"]["deflection_max"] == pytest.approx(c.elastic["deflection_max"], rel=1e-12)
    assert doc["elastic"]["wrench"] == [0.0, 0.0, -50.0, 0.0, 0.0, 0.0]
    with pytest.raises(SystemExit, match="--deflection-mm needs --wrench"):
        run_json(capsys, [*argv, "--deflection-mm", "0.01", "--json"])


def test_compare_json_matches_schema(capsys):
    argv = ["compare", "orthoglide", "linear_delta", "--grid", "2", "--gap-samples", "2", "--check-samples", "20"]
    status, doc = run_json(capsys, [*argv, "--json"])
    assert status == 0
    check("compare", doc)
    status, doc = run_json(
        capsys, ["compare", "orthoglide", "--grid", "2", "--gap-samples", "2", "--no-synthesis", "--json"]
    )
    check("compare", doc)
