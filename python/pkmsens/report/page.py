"""The page: a small document model (sections of paragraphs, lists, figures, tables and verdicts)
written as Markdown (report.md), and the same Markdown rendered to HTML (index.html) by
markdown-it-py inside a Jinja2 template (a viewport meta tag, inline styles, no scripts, every
link relative). Display formulas are TeX ($$ ... $$ in the Markdown) typeset at build time by matplotlib's
mathtext into inline SVG in the HTML (offline: no script, no font, no network). Texts use Markdown
inline markup: **bold**, *emphasis*, `code`, [text](href).
"""

from __future__ import annotations

import functools
import hashlib
import io
import re
from dataclasses import dataclass, field
from html import escape as html_escape

import jinja2
from markdown_it import MarkdownIt
from markupsafe import Markup


@dataclass
class Figure:
    number: str  # report figure number, e.g. "21a" or "B1"
    path: str  # figure file shown on the page (PNG if written, else SVG), relative
    title: str
    caption: str = ""  # what is drawn and how (ours)
    paper: str = ""  # the paper's caption / statement (theirs)
    ours: str = ""  # what we find, with numbers
    data: list = field(default_factory=list)  # relative paths of the data behind it
    alternates: list = field(default_factory=list)  # the same figure in other formats (SVG)

    @property
    def anchor(self) -> str:
        return "fig-" + self.number.lower().replace(" ", "")


@dataclass
class Table:
    header: list
    rows: list
    caption: str = ""
    number: str = ""
    data: list = field(default_factory=list)

    def __post_init__(self):
        for h in self.header:
            if not str(h).strip():
                raise ValueError(f"table {self.caption!r}: every header cell needs a text")

    @property
    def anchor(self) -> str:
        return "table-" + self.number.lower().replace(" ", "") if self.number else ""


@dataclass
class Verdict:
    item: str  # "1" .. "9", or a letter for claims beyond the numbered statements
    title: str
    paper: str  # what the paper says
    verdict: str  # "holds", "partly holds", "differs", "undecidable", "not yet checked"
    evidence: list  # list of text lines (ours, with numbers)
    why: str = ""
    headline: str = ""  # one line for the summary table (ours against the paper's)

    @property
    def anchor(self) -> str:
        return f"statement-{self.item}"


@dataclass
class Section:
    id: str
    title: str
    blocks: list = field(default_factory=list)
    level: int = 2

    def p(self, text: str) -> Section:
        self.blocks.append(("p", text))
        return self

    def math(self, tex: str) -> Section:
        """A display formula (TeX, the subset matplotlib's mathtext typesets): $$ ... $$ in report.md, an inline
        SVG typeset at build time in index.html (offline, no script)."""
        self.blocks.append(("math", tex))
        return self

    def items(self, lines) -> Section:
        self.blocks.append(("list", list(lines)))
        return self

    def add(self, block):
        self.blocks.append(block)
        return block


# ---- Markdown --------------------------------------------------------------------------------
_FLANKING_UNDERSCORE = re.compile(r"(?<![A-Za-z0-9\\])_|_(?![A-Za-z0-9])")


def md_text(text) -> str:
    """Our texts use _ for subscripts (p_x, |C|_F), never for emphasis: an underscore that is not
    inside a word is escaped so that Markdown cannot read it as emphasis."""
    return _FLANKING_UNDERSCORE.sub(r"\\_", str(text))


def _md_cell(text) -> str:
    return md_text(text).replace("|", "\\|").replace("\n", " ")


def _is_number(text: str) -> bool:
    s = text.strip().replace("−", "-").replace(" ± ", "").replace("±", "")
    for unit in (" mm", " deg", " rad", " %", " s"):
        s = s.removesuffix(unit)
    s = s.replace(",", "").replace(" ", "")
    if not s:
        return False
    try:
        float(s)
        return True
    except ValueError:
        return False


def _table_md(t: Table) -> str:
    lines = []
    if t.anchor:
        lines += [f'<a id="{t.anchor}"></a>', ""]
    if t.caption:
        lines += [f"**{md_text(t.caption)}**", ""]
    numeric = [bool(t.rows) and all(_is_number(str(r[j])) for r in t.rows if j < len(r)) for j in range(len(t.header))]
    lines.append("| " + " | ".join(_md_cell(h) for h in t.header) + " |")
    lines.append("|" + "|".join("---:" if n else "---" for n in numeric) + "|")
    for row in t.rows:
        lines.append("| " + " | ".join(_md_cell(c) for c in row) + " |")
    if t.data:
        lines += ["", "Data: " + ", ".join(f"[{d}]({d})" for d in t.data)]
    return "\n".join(lines)


def _figure_md(f: Figure) -> str:
    title, caption = md_text(f.title), md_text(f.caption)
    lines = [
        f'<a id="{f.anchor}"></a>',
        "",
        f"![Figure {f.number}: {title}]({f.path})",
        "",
        f"**Figure {f.number}. {title}** {caption}".rstrip(),
        "",
    ]
    if f.paper:
        lines += [f"> **Paper:** {md_text(f.paper)}", ""]
    if f.ours:
        lines += [f"**Ours:** {md_text(f.ours)}", ""]
    lines.append("Files: " + ", ".join(f"[{d}]({d})" for d in [f.path, *f.alternates, *f.data]))
    return "\n".join(lines)


def _verdict_md(v: Verdict) -> str:
    lines = [
        f'<a id="{v.anchor}"></a>',
        "",
        f"### Statement {v.item}: {md_text(v.title)} — **{v.verdict.upper()}**",
        "",
        f"> **Paper:** {md_text(v.paper)}",
        "",
        "**Evidence (ours):**",
        "",
    ]
    lines += [f"- {md_text(e)}" for e in v.evidence]
    if v.why:
        lines += ["", f"**Why:** {md_text(v.why)}"]
    return "\n".join(lines)


def _block_md(b) -> str:
    if isinstance(b, tuple):
        kind, val = b
        if kind == "math":
            return f"$$ {val} $$"
        return md_text(val) if kind == "p" else "\n".join(f"- {md_text(x)}" for x in val)
    if isinstance(b, Figure):
        return _figure_md(b)
    if isinstance(b, Table):
        return _table_md(b)
    if isinstance(b, Verdict):
        return _verdict_md(b)
    raise TypeError(f"unknown block {type(b).__name__}")


def render_markdown(title: str, subtitle: str, sections: list, toc: bool = True, lead: int = 0) -> str:
    """The whole page as Markdown: title, subtitle, the first ``lead`` sections, the contents (a
    nested list linking every section), then the other sections."""
    out = [f"# {md_text(title)}", "", md_text(subtitle), ""]

    def emit(s):
        out.extend([f'<a id="{s.id}"></a>', "", "#" * s.level + " " + md_text(s.title), ""])
        for b in s.blocks:
            out.extend([_block_md(b), ""])

    for s in sections[:lead]:
        emit(s)
    if toc:
        out += ['<a id="contents"></a>', "", "## Contents", ""]
        for s in sections:
            out.append(("  " if s.level > 2 else "") + f"- [{md_text(s.title)}](#{s.id})")
        out.append("")
    for s in sections[lead:]:
        emit(s)
    return "\n".join(out).rstrip() + "\n"


# ---- HTML ------------------------------------------------------------------------------------
CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1080px;margin:1.5em auto;
     padding:0 1em;line-height:1.45;color:#1d1d1d}
h1{font-size:1.7em;margin-bottom:.2em} h2{border-bottom:2px solid #ccd;padding-bottom:.2em;margin-top:2.2em}
h3{margin-top:1.6em}
code{background:#f2f2f5;padding:0 .25em;border-radius:3px;font-size:.92em}
.tablewrap{overflow-x:auto}
table{border-collapse:collapse;margin:.8em 0;font-size:.92em}
th,td{border:1px solid #bbc;padding:.25em .55em;vertical-align:top}
th{background:#eef0f6;text-align:left}
td{font-variant-numeric:tabular-nums}
img{max-width:100%;height:auto;display:block;margin:.6em auto;border:1px solid #dde;border-radius:4px}
blockquote{background:#fff8e6;border-left:4px solid #e0b040;padding:.3em .7em;margin:.5em 0}
blockquote p{margin:.2em 0}
ul ul{margin:.1em 0}
div.formula{margin:.6em 0;overflow-x:auto}
svg.formula{display:block;margin:0 auto;max-width:none;height:auto}
.verdict{padding:0 .35em;border-radius:3px;font-weight:600;white-space:nowrap}
.v-holds{background:#d9f2dd;color:#11601f}
.v-partly{background:#fff0c2;color:#6b4d00}
.v-differs{background:#fbd9d7;color:#8a1c14}
.v-undecidable,.v-notyet{background:#e6e6ee;color:#33334d}
"""
VERDICT_CLASS = {
    "holds": "v-holds",
    "partly holds": "v-partly",
    "differs": "v-differs",
    "undecidable": "v-undecidable",
    "not yet checked": "v-notyet",
}
_VERDICT_STRONG = re.compile(r"<strong>(" + "|".join(v.upper() for v in VERDICT_CLASS) + r")</strong>")
_VERDICT_CELL = re.compile(r"<td>(" + "|".join(VERDICT_CLASS) + r")</td>")


def colour_verdicts(html: str) -> str:
    """Verdicts in colour on the HTML page (the headings' bold verdict and the verdict cells of the tables):
    green holds, amber partly holds, red differs, grey undecidable / not yet checked."""
    html = _VERDICT_STRONG.sub(
        lambda mo: f'<strong class="verdict {VERDICT_CLASS[mo.group(1).lower()]}">{mo.group(1)}</strong>', html
    )
    return _VERDICT_CELL.sub(
        lambda mo: f'<td><span class="verdict {VERDICT_CLASS[mo.group(1)]}">{mo.group(1)}</span></td>', html
    )


TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{{ title }}</title>
<style>{{ css }}</style>
</head>
<body>
<main>
{{ body }}
</main>
</body>
</html>
"""

_MD = MarkdownIt("commonmark", {"html": True, "typographer": False}).enable("table")


def _wrap_tables(md: MarkdownIt) -> None:
    """Tables in a scrolling box (narrow screens); markdown-it's own renderer otherwise."""

    def table_open(self, tokens, idx, options, env):
        return '<div class="tablewrap"><table>\n'

    def table_close(self, tokens, idx, options, env):
        return "</table></div>\n"

    md.add_render_rule("table_open", table_open)
    md.add_render_rule("table_close", table_close)


_wrap_tables(_MD)
_ENV = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)


def markdown_to_html(text: str) -> str:
    """Markdown (CommonMark + tables, raw HTML anchors allowed) to an HTML fragment."""
    return _MD.render(text)


@functools.lru_cache(maxsize=256)
def tex_svg(tex: str) -> str:
    """The formula typeset by matplotlib's mathtext as an SVG document (text; glyphs as paths: no font needed)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import mathtext
    from matplotlib.font_manager import FontProperties

    buf = io.BytesIO()
    with matplotlib.rc_context({"svg.hashsalt": "pkmsens", "mathtext.fontset": "dejavusans"}):
        mathtext.math_to_image(f"${tex}$", buf, prop=FontProperties(size=14), format="svg")
    return buf.getvalue().decode("utf-8")


_MATH_LINE = re.compile(r"^\$\$ (.+) \$\$$", re.M)


def _inline_svg(tex: str) -> str:
    """The typeset formula as an inline <svg> element: no XML prolog, no metadata (no date, no outside URL),
    its glyph ids prefixed by a hash of the formula (unique on the page), labelled for screen readers."""
    svg = tex_svg(tex)
    svg = svg[svg.index("<svg") :]
    svg = re.sub(r"\s*<metadata>.*?</metadata>", "", svg, flags=re.S)
    svg = re.sub(r"<!--.*?-->", "", svg, flags=re.S)
    svg = re.sub(r"\s*<style[^>]*>.*?</style>", "", svg, flags=re.S)  # its '*' rule would reach the page
    key = "f" + hashlib.sha1(tex.encode("utf-8")).hexdigest()[:8] + "-"
    svg = re.sub(r'id="([^"]+)"', lambda mo: f'id="{key}{mo.group(1)}"', svg)
    svg = re.sub(r'href="#([^"]+)"', lambda mo: f'href="#{key}{mo.group(1)}"', svg)
    label = html_escape(tex, quote=True)
    return svg.replace("<svg ", f'<svg class="formula" role="img" aria-label="{label}" ', 1).strip()


def typeset_formulas(markdown_text: str) -> str:
    """Every display formula line ($$ tex $$) of the Markdown replaced by an HTML block holding the formula
    typeset as an inline SVG (the page stays self-contained: no script, no font, no file, no network)."""
    return _MATH_LINE.sub(lambda mo: f'<div class="formula">{_inline_svg(mo.group(1))}</div>', markdown_text)


def render_html(title: str, markdown_text: str) -> str:
    """The whole page: the Markdown of render_markdown rendered into the template, its formulas typeset."""
    body = Markup(colour_verdicts(markdown_to_html(typeset_formulas(markdown_text))))
    return _ENV.from_string(TEMPLATE).render(title=title, css=Markup(CSS), body=body)
