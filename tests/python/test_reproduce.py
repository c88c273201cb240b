"""`pkmsens reproduce --quick`: every figure, table and data file is written, and the page (HTML and
Markdown) names and links each of them. Content, not pixels."""
import csv
import json
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

PAPER_FIGURES = ["1-3", "4", "5", "6", "7", "8", "9", "10", "11", "12", "13", "14", "15",
                 "21a", "21b", "22a", "22b", "23a", "23b", "24a", "24b", "25a", "25b", "26a", "26b"]
EXTRA_FIGURES = ["E1", "E2", "E3", "E4", "B1", "B2", "B3", "B4", "B5"]
PAPER_TABLE1 = ("0.8468", "0.9683", "0.7276", "0.9691", "0.9690", "0.9453")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "report"
    run = subprocess.run([sys.executable, "-m", "pkmsens", "reproduce", "--quick", "--out", str(out), "--seed", "3",
                          "--no-progress"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    html = (out / "index.html").read_text(encoding="utf-8")
    md = (out / "report.md").read_text(encoding="utf-8")
    return {"out": out, "stdout": run.stdout, "stderr": run.stderr, "html": html, "md": md}


def figure_files(out):
    return sorted(p.relative_to(out).as_posix() for p in (out / "figures").glob("*.png"))


def test_command_reports_what_it_wrote(report):
    assert "report written to" in report["stdout"]
    assert "statements:" in report["stdout"]
    assert report["stderr"].strip() == ""          # --no-progress: no bars, no warnings


def test_every_paper_figure_and_extra_figure_is_on_both_pages(report):
    for num in PAPER_FIGURES + EXTRA_FIGURES:
        assert f"Figure {num}." in report["html"], num
        assert f"**Figure {num}." in report["md"], num
    # one PNG per figure number, each a real PNG
    pngs = figure_files(report["out"])
    assert len(pngs) == len(PAPER_FIGURES) + len(EXTRA_FIGURES)
    for rel in pngs:
        data = (report["out"] / rel).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, rel
        assert f'src="{rel}"' in report["html"], rel
        assert f"]({rel})" in report["md"], rel


def test_every_data_file_is_linked_and_readable(report):
    out = report["out"]
    files = sorted(p.relative_to(out).as_posix() for p in (out / "data").iterdir())
    assert any(f.endswith(".csv") for f in files) and any(f.endswith(".json") for f in files)
    for rel in files:
        assert f'href="{rel}"' in report["html"], rel
        assert f"]({rel})" in report["md"], rel
        if rel.endswith(".json"):
            json.loads((out / rel).read_text())
        else:
            lines = [ln for ln in (out / rel).read_text().splitlines() if not ln.startswith("#")]
            rows = list(csv.reader(lines))
            assert len(rows) >= 2, rel                                   # header and data
            assert all(len(r) == len(rows[0]) for r in rows), rel
            assert (out / rel).read_text().startswith("# "), rel          # a comment says what and units


def test_links_and_anchors_resolve(report):
    out, html, md = report["out"], report["html"], report["md"]
    ids = set(re.findall(r'id="([^"]+)"', html))
    for target in re.findall(r'(?:href|src)="([^"]+)"', html):
        if target.startswith("#"):
            assert target[1:] in ids, target
        else:
            assert not re.match(r"[a-z]+://", target), target             # self-contained: no remote links
            assert (out / target).exists(), target
    md_ids = set(re.findall(r'<a id="([^"]+)"></a>', md))
    for target in re.findall(r"\]\(([^)\s]+)\)", md):
        if target.startswith("#"):
            assert target[1:] in md_ids, target
        else:
            assert (out / target).exists(), target
    # a table of contents linking every section
    assert 'id="contents"' in html and "## Contents" in md
    for sec in ("summary", "conventions", "linkage", "dvm", "table1", "statements", "explore", "beyond", "files"):
        assert f'href="#{sec}"' in html and f"](#{sec})" in md, sec


def test_table1_beside_the_papers_numbers(report):
    out, html = report["out"], report["html"]
    for v in PAPER_TABLE1:
        assert v in html
    lines = [ln for ln in (out / "data/table1.csv").read_text().splitlines() if not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    assert {r["pose"] for r in rows} == {"Q1", "O", "Q2"}
    assert len(rows) == 6                                                 # default and closest conventions
    for r in rows:
        for q in ("position", "orientation"):
            mc, se, cf = float(r[f"mc_p_{q}"]), float(r[f"mc_se_{q}"]), float(r[f"cf_p_{q}"])
            assert 0 <= mc <= 1 and 0 <= cf <= 1
            assert abs(mc - cf) <= 5 * se + 2e-3, r                        # Monte Carlo agrees with the closed form
    # the paper's values are in their own column, never in ours
    for r in rows:
        assert r["mc_p_position"] not in PAPER_TABLE1 and r["cf_p_position"] not in PAPER_TABLE1


def test_every_statement_has_a_verdict_and_evidence(report):
    out, html, md = report["out"], report["html"], report["md"]
    st = json.loads((out / "data/statements.json").read_text())
    assert [s["item"] for s in st] == [str(i) for i in range(1, 10)]
    for s in st:
        assert s["verdict"] in ("holds", "partly holds", "differs")
        assert s["evidence"] and s["paper"] and s["headline"]
        assert f'id="statement-{s["item"]}"' in html
        assert f"### Statement {s['item']}:" in md
    # the linkage facts at O and Q2 are exact and do not depend on --quick
    by = {s["item"]: s for s in st}
    assert by["1"]["verdict"] == "holds" and by["5"]["verdict"] == "holds"
    assert "1.8370" in " ".join(by["2"]["evidence"]) and "2.0309" in " ".join(by["2"]["evidence"])


def test_conventions_and_figure_numbering_are_stated(report):
    html = report["html"]
    for text in ("k_sigma = 3", "start of the stroke", "21^3", "raw", "sensi-px-Cu", "deltar-vardim-varang",
                 "deltatheta-vardim-varang", "calcul-deltap-deltatheta", "distr-Q1", "distr-iso", "distr-Q2",
                 "rob-Q2-sensi-p", "influence_pxpypzp"):
        assert text in html, text
    res = json.loads((report["out"] / "data/results.json").read_text())
    assert res["settings"]["quick"] is True
    assert set(res["closest_convention"]) >= {"set", "k_sigma", "a", "rms"}
    paper_vals = json.loads((report["out"] / "data/paper_values.json").read_text())
    assert paper_vals["TABLE1_POSITION"] == [0.8468, 0.9683, 0.7276]


def test_same_seed_same_numbers(report, tmp_path):
    """The report is reproducible: a second run with the same seed writes the same Table 1."""
    out = tmp_path / "again"
    run = subprocess.run([sys.executable, "-m", "pkmsens", "reproduce", "--quick", "--out", str(out), "--seed", "3",
                          "--threads", "1", "--no-progress"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    a = (report["out"] / "data/table1.csv").read_text()
    b = (out / "data/table1.csv").read_text()
    assert a == b


def test_page_markup():
    from pkmsens.report.page import inline_html
    assert inline_html("**a** `b` [c](d.png) <x>") == '<strong>a</strong> <code>b</code> <a href="d.png">c</a> &lt;x&gt;'
    from pkmsens.report.reproduce import coincident_groups
    x = np.linspace(0, 1, 5)
    assert coincident_groups(["u", "v", "w"], [x, x.copy(), x + 1]) == [["u", "v"]]
