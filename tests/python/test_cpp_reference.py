"""The C++ reference (docs: mkdoxy over Doxygen) is complete: Doxygen reads the installed headers
(include/pkmsens/) and every public class, struct, function and header there has a /// comment,
so no public name is missing from the site's C++ pages. Entities of pkmsens::detail are
internals and are not required (they are excluded from the reference)."""

import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _text(node) -> str:
    return "".join(node.itertext()).strip() if node is not None else ""


@pytest.fixture(scope="module")
def xml_dir(tmp_path_factory):
    if shutil.which("doxygen") is None:
        pytest.skip("doxygen is missing (scripts/bootstrap.sh installs it)")
    out = tmp_path_factory.mktemp("doxygen")
    cfg = "\n".join(
        [
            f"INPUT = {ROOT / 'include' / 'pkmsens'} {ROOT / 'generated' / 'pkmsens' / 'machine_code.hpp'}",
            "FILE_PATTERNS = *.hpp",
            "RECURSIVE = NO",
            "EXTRACT_ALL = YES",
            "JAVADOC_AUTOBRIEF = YES",
            "GENERATE_HTML = NO",
            "GENERATE_LATEX = NO",
            "GENERATE_XML = YES",
            f"OUTPUT_DIRECTORY = {out}",
            "QUIET = YES",
            "WARNINGS = NO",
        ]
    )
    subprocess.run(["doxygen", "-"], input=cfg, text=True, check=True, capture_output=True, timeout=120)
    return out / "xml"


def test_every_public_header_class_and_function_is_documented(xml_dir):
    undocumented, seen = [], {"file": 0, "class": 0, "function": 0}
    for path in sorted(xml_dir.glob("*.xml")):
        if path.name in ("index.xml", "Doxyfile.xml"):
            continue
        for comp in ET.parse(path).getroot().iter("compounddef"):
            kind, name = comp.get("kind"), _text(comp.find("compoundname"))
            if "detail" in name.split("::"):
                continue
            documented = _text(comp.find("briefdescription")) or _text(comp.find("detaileddescription"))
            if kind == "file":
                seen["file"] += 1
                if not documented:
                    undocumented.append(f"header {name}")
            elif kind in ("class", "struct"):
                seen["class"] += 1
                if not documented:
                    undocumented.append(f"{kind} {name}")
            if kind == "namespace" and name == "pkmsens":
                for member in comp.iter("memberdef"):
                    if member.get("kind") != "function":
                        continue
                    seen["function"] += 1
                    if not (_text(member.find("briefdescription")) or _text(member.find("detaileddescription"))):
                        undocumented.append(
                            f"function pkmsens::{_text(member.find('name'))}{_text(member.find('argsstring'))}"
                        )
    headers = sorted(p.name for p in (ROOT / "include" / "pkmsens").glob("*.hpp")) + ["machine_code.hpp"]
    assert seen["file"] == len(headers), (seen, headers)
    assert seen["class"] > 10 and seen["function"] > 20, seen
    assert not undocumented, "no /// comment (so nothing in the C++ reference): " + "; ".join(undocumented)
