"""A tiny document model written out twice: as one self-contained HTML page (PNG figures linked
relatively, styles inline) and as the same content in Markdown.

Inline markup in every text: **bold**, `code`, [text](href); maths as plain unicode.
"""
from __future__ import annotations

import html
import re
from dataclasses import dataclass, field


@dataclass
class Figure:
    number: str            # report figure number, e.g. "21a" or "B1"
    path: str              # PNG path relative to the page
    title: str
    caption: str = ""      # what is drawn and how (ours)
    paper: str = ""        # the paper's caption / statement (theirs)
    ours: str = ""         # what we find, with numbers
    data: list = field(default_factory=list)   # relative paths of the data behind it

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

    @property
    def anchor(self) -> str:
        return "table-" + self.number.lower().replace(" ", "") if self.number else ""


@dataclass
class Verdict:
    item: str               # "1" .. "9"
    title: str
    paper: str              # what the paper says
    verdict: str            # "holds", "partly holds", "differs"
    evidence: list          # list of text lines (ours, with numbers)
    why: str = ""
    headline: str = ""      # one line for the summary table (ours against the paper's)

    @property
    def anchor(self) -> str:
        return f"statement-{self.item}"


@dataclass
class Section:
    id: str
    title: str
    blocks: list = field(default_factory=list)
    level: int = 2

    def p(self, text):
        self.blocks.append(("p", text))
        return self

    def items(self, lines):
        self.blocks.append(("list", list(lines)))
        return self

    def add(self, block):
        self.blocks.append(block)
        return block


# ---------------------------------------------------------------------------------------
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_CODE = re.compile(r"`([^`]+)`")


def inline_html(text: str) -> str:
    out = html.escape(str(text), quote=False)
    out = _CODE.sub(lambda m: f"<code>{m.group(1)}</code>", out)
    out = _BOLD.sub(lambda m: f"<strong>{m.group(1)}</strong>", out)
    out = _LINK.sub(lambda m: f'<a href="{html.escape(m.group(2))}">{m.group(1)}</a>', out)
    return out


def _md_cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


VERDICT_CLASS = {"holds": "ok", "partly holds": "partly", "differs": "bad"}

CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1040px;margin:2em auto;
     padding:0 1.2em;line-height:1.45;color:#1d1d1d}
h1{font-size:1.7em;margin-bottom:.2em} h2{border-bottom:2px solid #ccd;padding-bottom:.2em;margin-top:2.2em}
h3{margin-top:1.6em}
code{background:#f2f2f5;padding:0 .25em;border-radius:3px;font-size:.92em}
table{border-collapse:collapse;margin:.8em 0;font-size:.92em}
th,td{border:1px solid #bbc;padding:.25em .55em;text-align:left;vertical-align:top}
th{background:#eef0f6}
td.num{text-align:right;font-variant-numeric:tabular-nums}
figure{margin:1.4em 0;padding:.6em;border:1px solid #dde;border-radius:6px;background:#fcfcfd}
figure img{max-width:100%;height:auto;display:block;margin:0 auto}
figcaption{font-size:.93em;margin-top:.5em}
.paper{background:#fff8e6;border-left:4px solid #e0b040;padding:.3em .6em;margin:.4em 0}
.ours{background:#eef6ff;border-left:4px solid #4a86d0;padding:.3em .6em;margin:.4em 0}
.verdict{border:1px solid #ccd;border-radius:6px;padding:.5em .9em;margin:1em 0}
.tag{display:inline-block;padding:0 .5em;border-radius:3px;font-weight:bold;color:white}
.tag.ok{background:#2e8b57}.tag.partly{background:#c98a00}.tag.bad{background:#c0392b}
nav ul{columns:2;font-size:.93em} .data{font-size:.85em;color:#555}
"""


def _render_table_html(t: Table) -> str:
    parts = []
    if t.anchor:
        parts.append(f'<table id="{t.anchor}">')
    else:
        parts.append("<table>")
    if t.caption:
        parts.append(f"<caption style='caption-side:top;text-align:left;font-weight:bold;padding:.3em 0'>"
                     f"{inline_html(t.caption)}</caption>")
    parts.append("<tr>" + "".join(f"<th>{inline_html(h)}</th>" for h in t.header) + "</tr>")
    for row in t.rows:
        cells = []
        for c in row:
            s = str(c)
            cls = ' class="num"' if re.fullmatch(r"[-+−]?[\d.,eE+\-±% ]+(mm|deg|rad)?", s.strip() or "x") else ""
            cells.append(f"<td{cls}>{inline_html(s)}</td>")
        parts.append("<tr>" + "".join(cells) + "</tr>")
    parts.append("</table>")
    if t.data:
        parts.append('<p class="data">Data: ' + ", ".join(
            f'<a href="{html.escape(d)}">{html.escape(d)}</a>' for d in t.data) + "</p>")
    return "\n".join(parts)


def _render_table_md(t: Table) -> str:
    lines = []
    if t.caption:
        lines.append(f"**{t.caption}**" if not t.caption.startswith("**") else t.caption)
        lines.append("")
    lines.append("| " + " | ".join(_md_cell(h) for h in t.header) + " |")
    lines.append("|" + "---|" * len(t.header))
    for row in t.rows:
        lines.append("| " + " | ".join(_md_cell(c) for c in row) + " |")
    if t.data:
        lines.append("")
        lines.append("Data: " + ", ".join(f"[{d}]({d})" for d in t.data))
    return "\n".join(lines)


def _render_figure_html(f: Figure) -> str:
    parts = [f'<figure id="{f.anchor}">',
             f'<img src="{html.escape(f.path)}" alt="Figure {html.escape(f.number)}: {html.escape(f.title)}">',
             f"<figcaption><strong>Figure {html.escape(f.number)}. {inline_html(f.title)}</strong> "
             f"{inline_html(f.caption)}"]
    if f.paper:
        parts.append(f'<div class="paper"><strong>Paper:</strong> {inline_html(f.paper)}</div>')
    if f.ours:
        parts.append(f'<div class="ours"><strong>Ours:</strong> {inline_html(f.ours)}</div>')
    links = [f'<a href="{html.escape(f.path)}">{html.escape(f.path)}</a>'] + [
        f'<a href="{html.escape(d)}">{html.escape(d)}</a>' for d in f.data]
    parts.append(f'<div class="data">Files: {", ".join(links)}</div>')
    parts.append("</figcaption></figure>")
    return "\n".join(parts)


def _render_figure_md(f: Figure) -> str:
    lines = [f'<a id="{f.anchor}"></a>', "",
             f"![Figure {f.number}: {f.title}]({f.path})", "",
             f"**Figure {f.number}. {f.title}** {f.caption}".rstrip(), ""]
    if f.paper:
        lines += [f"> **Paper:** {f.paper}", ""]
    if f.ours:
        lines += [f"**Ours:** {f.ours}", ""]
    lines.append("Files: " + ", ".join(f"[{d}]({d})" for d in [f.path] + list(f.data)))
    return "\n".join(lines)


def _render_verdict_html(v: Verdict) -> str:
    cls = VERDICT_CLASS.get(v.verdict, "partly")
    ev = "".join(f"<li>{inline_html(e)}</li>" for e in v.evidence)
    why = f"<p><strong>Why:</strong> {inline_html(v.why)}</p>" if v.why else ""
    return (f'<div class="verdict" id="{v.anchor}"><h3>Statement {v.item}: {inline_html(v.title)} '
            f'<span class="tag {cls}">{html.escape(v.verdict)}</span></h3>'
            f'<div class="paper"><strong>Paper:</strong> {inline_html(v.paper)}</div>'
            f'<p><strong>Evidence (ours):</strong></p><ul>{ev}</ul>{why}</div>')


def _render_verdict_md(v: Verdict) -> str:
    lines = [f'<a id="{v.anchor}"></a>', "", f"### Statement {v.item}: {v.title} — **{v.verdict.upper()}**", "",
             f"> **Paper:** {v.paper}", "", "**Evidence (ours):**", ""]
    lines += [f"- {e}" for e in v.evidence]
    if v.why:
        lines += ["", f"**Why:** {v.why}"]
    return "\n".join(lines)


def render_html(title: str, subtitle: str, sections: list) -> str:
    toc = []
    for s in sections:
        indent = "" if s.level <= 2 else "&nbsp;&nbsp;&nbsp;"
        toc.append(f'<li>{indent}<a href="#{s.id}">{inline_html(s.title)}</a></li>')
    body = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
            f"<style>{CSS}</style></head><body>",
            f"<h1>{html.escape(title)}</h1><p>{inline_html(subtitle)}</p>",
            '<nav><h2 id="contents">Contents</h2><ul>' + "".join(toc) + "</ul></nav>"]
    for s in sections:
        body.append(f'<h{s.level} id="{s.id}">{inline_html(s.title)}</h{s.level}>')
        for kind, *rest in (b if isinstance(b, tuple) else ("obj", b) for b in s.blocks):
            if kind == "p":
                body.append(f"<p>{inline_html(rest[0])}</p>")
            elif kind == "list":
                body.append("<ul>" + "".join(f"<li>{inline_html(x)}</li>" for x in rest[0]) + "</ul>")
            else:
                obj = rest[0]
                if isinstance(obj, Figure):
                    body.append(_render_figure_html(obj))
                elif isinstance(obj, Table):
                    body.append(_render_table_html(obj))
                elif isinstance(obj, Verdict):
                    body.append(_render_verdict_html(obj))
    body.append("</body></html>\n")
    return "\n".join(body)


def render_markdown(title: str, subtitle: str, sections: list) -> str:
    out = [f"# {title}", "", subtitle, "", "## Contents", ""]
    for s in sections:
        indent = "  " if s.level > 2 else ""
        out.append(f"{indent}- [{s.title}](#{s.id})")
    out.append("")
    for s in sections:
        out += [f'<a id="{s.id}"></a>', "", "#" * s.level + " " + s.title, ""]
        for kind, *rest in (b if isinstance(b, tuple) else ("obj", b) for b in s.blocks):
            if kind == "p":
                out += [rest[0], ""]
            elif kind == "list":
                out += [f"- {x}" for x in rest[0]] + [""]
            else:
                obj = rest[0]
                if isinstance(obj, Figure):
                    out += [_render_figure_md(obj), ""]
                elif isinstance(obj, Table):
                    out += [_render_table_md(obj), ""]
                elif isinstance(obj, Verdict):
                    out += [_render_verdict_md(obj), ""]
    return "\n".join(out) + "\n"
