"""The README and the documentation pages (docs/**/*.md) are true: their examples run and their
references match the code.

- every ```python block runs (a fresh interpreter per block, warnings as errors); a block that is
  not meant to run is marked by a `<!-- no-run -->` line just before it;
- every ```cpp block with a main() compiles with g++ against the library (build/cpp/libpkmsens.a
  when it is up to date, else the PKMSENS_SOURCES of CMakeLists.txt compiled here) and exits 0;
- every ```cmake snippet names the package and the exported target that CMakeLists.txt installs;
- every `pkmsens ...` (or `bash scripts/run.sh ARGS`) line of a ```sh block parses, and is run
  for real (reproduce once, with --quick into a temporary folder);
- docs/cli.md pastes the `--help` of the top level and of every command that exists (found by
  walking the parser, so a new command is required as soon as it is registered), each exactly
  the current output at 80 columns; `python tests/python/test_docs.py --update-cli-help`
  rewrites them (and appends the missing ones);
- docs/api/python.md names every public name of pkmsens.__all__, every public attribute of the
  machine, result and tolerance classes, every key of machines(), and the signatures it shows
  (argument names and defaults) are the real ones; docs/api/cpp.md describes every header of
  include/pkmsens;
- docs/math.md has every stable anchor, and every `docs/math.md#<anchor>` cited anywhere in the
  repository (code comments, docstrings, pages) exists;
- every section of docs/math.md ends with its `Implemented in ... · Tested in ...` line, and every
  file that line names exists (one test under tests/ at least).

The site itself is built by scripts/test.sh (`mkdocs build --strict`: broken links and anchors,
a notebook cell that fails). Takes about 30-40 s (the reproduce run about 13 s; 20 s more if the
C++ library must be compiled).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import difflib
import inspect
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import pkmsens
from pkmsens import cli

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
CLI_PAGE = DOCS / "cli.md"
API_PY = DOCS / "api" / "python.md"
API_CPP = DOCS / "api" / "cpp.md"
MATH = DOCS / "math.md"
NO_RUN = "<!-- no-run -->"

# The anchors of docs/math.md that code comments cite as docs/math.md#<anchor>: never remove one.
STABLE_ANCHORS = (
    "machine-model kinematics linkage-method raw-errors exact-model closed-forms sensitivity-indices "
    "tolerance-analysis worst-case closed-form-probability monte-carlo gaussian-shortcut "
    "paper-reproduction machine-files linear-delta calibration measurements identifiability "
    "observability measurement-design identification compensation firmware synthesis cost-model "
    "contributions paper-gaps priors stroke"
).split()


# ---- reading the pages -------------------------------------------------------------------------
@dataclasses.dataclass
class Block:
    page: str  # path relative to the repository root
    lang: str
    line: int  # 1-based line of the opening fence
    code: str
    no_run: bool  # preceded by the NO_RUN marker
    section: str  # the enclosing "## " heading

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def read_blocks(path: pathlib.Path) -> list[Block]:
    page = path.relative_to(ROOT).as_posix()
    blocks, lines = [], path.read_text(encoding="utf-8").splitlines()
    section, i = "", 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("## "):
            section = line[3:].strip()
        m = re.match(r"^```(\S*)\s*$", line)
        if m:
            start, body = i, []
            i += 1
            while i < len(lines) and lines[i].rstrip() != "```":
                body.append(lines[i])
                i += 1
            if i == len(lines):
                raise AssertionError(f"{page}:{start + 1}: unterminated code block")
            prev = next((lines[k].strip() for k in range(start - 1, -1, -1) if lines[k].strip()), "")
            blocks.append(Block(page, m.group(1), start + 1, "\n".join(body) + "\n", prev == NO_RUN, section))
        i += 1
    return blocks


PAGES = [README] + sorted(DOCS.rglob("*.md"))
BLOCKS = [b for page in PAGES for b in read_blocks(page)]


def blocks_of(lang: str) -> list[Block]:
    return [b for b in BLOCKS if b.lang == lang]


def ids(blocks):
    return [b.where for b in blocks]


def test_pages_exist():
    for page in (
        "index.md",
        "getting-started.md",
        "concepts.md",
        "math.md",
        "cli.md",
        "machine-files.md",
        "tolerances.md",
        "architecture.md",
        "api/python.md",
        "api/cpp.md",
        "api/reference.md",
    ):
        assert (DOCS / page).is_file(), f"docs/{page} went missing"


def test_readme_is_short_and_keeps_the_quick_start():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) < 200, "the README grew past 200 lines: move the details to docs/"
    quick = [b for b in read_blocks(README) if b.section == "Quick start" and b.lang == "sh"]
    assert quick, "the README's quick start went missing"
    commands = [line.split("#")[0].strip() for line in quick[0].code.splitlines()]
    assert commands[:2] == ["bash scripts/run.sh", "bash scripts/test.sh"], commands


# ---- Python examples ---------------------------------------------------------------------------
PY_BLOCKS = blocks_of("python")


def test_pages_have_python_examples():
    assert any(b.page == "README.md" for b in PY_BLOCKS), "the README's Python example went missing"
    assert len(PY_BLOCKS) >= 5, "the Python examples of the pages went missing"


@pytest.mark.parametrize("block", PY_BLOCKS, ids=ids(PY_BLOCKS))
def test_python_block_runs(block, tmp_path):
    if block.no_run:
        pytest.skip(f"marked {NO_RUN}")
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, "-W", "error", "-c", block.code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, f"the ```python block at {block.where} ({block.section}) failed:\n{out.stderr}"


# ---- C++ examples ------------------------------------------------------------------------------
CPP_BLOCKS = [b for b in blocks_of("cpp") if re.search(r"\bint\s+main\s*\(", b.code)]
CXX = os.environ.get("CXX", "g++")


def _version_include() -> str:
    """A folder with pkmsens/version.hpp (CMake writes it into the build folder; rendered here from
    cmake/version.hpp.in with the version of CMakeLists.txt, as CMake does)."""
    version = re.search(r"project\(pkmsens VERSION ([0-9]+)\.([0-9]+)\.([0-9]+)", (ROOT / "CMakeLists.txt").read_text())
    major, minor, patch = version.groups()
    text = (ROOT / "cmake" / "version.hpp.in").read_text()
    for key, val in (("MAJOR", major), ("MINOR", minor), ("PATCH", patch)):
        text = text.replace(f"@PROJECT_VERSION_{key}@", val)
    text = text.replace("@PROJECT_VERSION@", f"{major}.{minor}.{patch}")
    folder = pathlib.Path(tempfile.mkdtemp(prefix="pkmsens-version-"))
    (folder / "pkmsens").mkdir()
    (folder / "pkmsens" / "version.hpp").write_text(text)
    # The plugin kit's hash (CMake writes pkmsens_kit_hash.hpp; derive computes the same).
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from derive import plugin

    (folder / "pkmsens_kit_hash.hpp").write_text(f'#pragma once\n#define PKMSENS_KIT_HASH "{plugin.kit().sha256()}"\n')
    return str(folder)


INCLUDES = ["-I", str(ROOT / "include"), "-I", str(ROOT / "generated"), "-I", _version_include()]
INCLUDES += ["-I", "/usr/include/eigen3"]


def cmake_sources() -> list[str]:
    text = (ROOT / "CMakeLists.txt").read_text()
    m = re.search(r"set\(PKMSENS_SOURCES\s+(.*?)\)", text, re.S)
    assert m, "CMakeLists.txt: no set(PKMSENS_SOURCES ...)"
    return m.group(1).split()


def sanitized_build(build: pathlib.Path) -> bool:
    cache = build / "CMakeCache.txt"
    return cache.is_file() and re.search(r"^PKMSENS_SANITIZE:BOOL=(ON|TRUE|1)\s*$", cache.read_text(), re.M) is not None


@pytest.fixture(scope="module")
def cpp_library(tmp_path_factory):
    """(link inputs, extra flags, how): build/cpp/libpkmsens.a if it is newer than every source and
    header, else the library sources compiled into a temporary folder."""
    assert shutil.which(CXX), f"{CXX} not found (scripts/bootstrap.sh installs g++)"
    sources = [ROOT / s for s in cmake_sources()]
    lib = ROOT / "build" / "cpp" / "libpkmsens.a"
    inputs = sources + sorted((ROOT / "include").rglob("*.hpp")) + sorted((ROOT / "generated").rglob("*.hpp"))
    inputs += sorted((ROOT / "src").rglob("*.hpp"))  # the private headers
    newest = max(p.stat().st_mtime for p in inputs)
    if lib.is_file() and lib.stat().st_mtime >= newest:
        flags = ["-fsanitize=address,undefined"] if sanitized_build(lib.parent) else []
        return [str(lib)], flags, f"linked against {lib}"
    out = tmp_path_factory.mktemp("pkmsens_lib")
    # the per-machine dual-number units CMake writes from cmake/differentiable.cpp.in
    template = (ROOT / "cmake" / "differentiable.cpp.in").read_text()
    registry = (ROOT / "generated" / "pkmsens" / "gen" / "machines.hpp").read_text()
    for name in re.findall(r"^  X\(([a-z0-9_]+), ", registry, re.M):
        unit = out / f"differentiable_{name}.cpp"
        unit.write_text(template.replace("@PKMSENS_DUAL_NAME@", name))
        sources.append(unit)

    def compile_one(src: pathlib.Path) -> pathlib.Path:
        obj = out / (src.stem + ".o")
        r = subprocess.run(
            [CXX, "-std=c++17", "-O1", "-DNDEBUG", *INCLUDES, "-I", str(ROOT / "src"), "-c", str(src), "-o", str(obj)],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, f"compiling {src.name} failed:\n{r.stderr}"
        return obj

    with ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1))) as pool:
        objects = list(pool.map(compile_one, sources))
    reason = "missing" if not lib.is_file() else "older than the sources"
    return [str(o) for o in objects], [], f"compiled from PKMSENS_SOURCES ({lib} {reason})"


def test_pages_have_cpp_examples():
    assert CPP_BLOCKS, "the C++ examples of the pages went missing"


@pytest.mark.parametrize("block", CPP_BLOCKS, ids=ids(CPP_BLOCKS))
def test_cpp_block_compiles_and_runs(block, cpp_library, tmp_path):
    if block.no_run:
        pytest.skip(f"marked {NO_RUN}")
    link, flags, how = cpp_library
    src, exe = tmp_path / "example.cpp", tmp_path / "example"
    src.write_text(block.code)
    r = subprocess.run(
        [CXX, "-std=c++17", "-O1", "-Wall", "-Wextra", *flags, *INCLUDES, str(src), *link, "-pthread", "-ldl"]
        + ["-o", str(exe)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, f"the ```cpp block at {block.where} does not compile ({how}):\n{r.stderr}"
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (
        f"the ```cpp block at {block.where} exits with {run.returncode} ({how}):\n{run.stdout}{run.stderr}"
    )


def test_cmake_snippets_match_the_installed_package():
    snippets = blocks_of("cmake")
    assert snippets, "the CMake snippet of the pages went missing"
    cml = (ROOT / "CMakeLists.txt").read_text()
    project = re.search(r"^project\((\w+)", cml, re.M).group(1)
    target, export = re.search(r"install\(TARGETS\s+(\w+)\s+EXPORT\s+(\w+)", cml).groups()
    namespace = re.search(rf"install\(EXPORT\s+{export}\s+NAMESPACE\s+(\S+)", cml).group(1)
    installed = namespace + target
    assert f"add_library({installed} ALIAS {target})" in cml, "the in-tree alias differs from the installed name"
    assert (ROOT / "cmake" / f"{project}Config.cmake.in").is_file()
    assert f"{project}Config.cmake" in cml
    for b in snippets:
        packages = re.findall(r"find_package\((\w+)", b.code)
        assert project in packages, f"{b.where}: find_package({project}) expected, got {packages}"
        linked = [
            t
            for args in re.findall(r"target_link_libraries\(([^)]*)\)", b.code)
            for t in args.split()[1:]
            if t not in ("PRIVATE", "PUBLIC", "INTERFACE")
        ]
        ours = [t for t in linked if t.startswith(project)]
        assert ours and all(t == installed for t in ours), (
            f"{b.where}: links {ours}, but CMakeLists.txt installs {installed}"
        )


# ---- command lines -----------------------------------------------------------------------------
def sh_commands() -> list[tuple[str, list[str]]]:
    """(page:line, argv of pkmsens) of every `pkmsens ARGS` or `bash scripts/run.sh ARGS` line of
    the ```sh blocks."""
    found = []
    for b in blocks_of("sh"):
        for k, line in enumerate(b.code.splitlines()):
            words = shlex.split(line, comments=True)
            if words[:1] == ["$"]:
                words = words[1:]
            where = f"{b.page}:{b.line + 1 + k}"
            if words[:1] == ["pkmsens"]:
                found.append((where, words[1:]))
            elif words[:2] == ["bash", "scripts/run.sh"] and len(words) > 2:
                found.append((where, words[2:]))
    return found


def test_scripts_in_sh_blocks_exist():
    for b in blocks_of("sh"):
        for line in b.code.splitlines():
            for script in re.findall(r"\bbash\s+(\S+\.sh)\b", line):
                assert (ROOT / script).is_file(), f"{b.where}: {script} does not exist"


def test_cli_commands_in_sh_blocks(tmp_path):
    commands = sh_commands()
    assert any(argv[:1] == ["sensitivity"] for _, argv in commands), "no pkmsens command shown in a ```sh block"
    parser = cli.build_parser()
    seen, reproduced = set(), False
    for where, argv in commands:
        try:
            parser.parse_args(argv)
        except SystemExit as exc:
            raise AssertionError(f"{where}: `pkmsens {shlex.join(argv)}` does not parse") from exc
        if tuple(argv) in seen:
            continue  # the same command shown on two pages runs once
        seen.add(tuple(argv))
        if argv[0] == "reproduce":
            if reproduced:
                continue  # parsing is enough: one real run checks the command
            out_dir = tmp_path / "report"
            argv = list(argv)
            if "--out" in argv:
                argv[argv.index("--out") + 1] = str(out_dir)
            else:
                argv += ["--out", str(out_dir)]
            argv += [a for a in ("--quick", "--no-progress") if a not in argv]
            reproduced = True
        r = subprocess.run(
            [sys.executable, "-m", "pkmsens", *argv],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=600,
            env=dict(os.environ, MPLBACKEND="Agg"),
        )
        assert r.returncode == 0 and r.stdout.strip(), (
            f"{where}: `pkmsens {shlex.join(argv)}` failed ({r.returncode}):\n{r.stderr}"
        )
        if argv[0] == "reproduce":
            assert (tmp_path / "report" / "index.html").is_file(), "reproduce wrote no index.html"


def cli_commands(parser: argparse.ArgumentParser | None = None, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Every command of the parser: () for the top level, ("sensitivity",), nested ones too."""
    parser = cli.build_parser() if parser is None else parser
    out = [prefix]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out += cli_commands(sub, prefix + (name,))
    return out


def help_blocks() -> dict[tuple[str, ...], Block]:
    """The ```text blocks of docs/cli.md whose first line is `$ pkmsens ... --help`."""
    out = {}
    for b in read_blocks(CLI_PAGE):
        first = b.code.split("\n", 1)[0]
        if first.startswith("$ pkmsens") and first.endswith("--help"):
            out[tuple(shlex.split(first)[2:-1])] = b
    return out


def current_help(args: tuple[str, ...]) -> str:
    env = dict(os.environ, COLUMNS="80", LINES="24")
    r = subprocess.run(
        [sys.executable, "-m", "pkmsens", *args, "--help"], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 0, r.stderr
    return r.stdout


def all_current_help() -> dict[tuple[str, ...], str]:
    commands = cli_commands()
    with ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1))) as pool:
        return dict(zip(commands, pool.map(current_help, commands)))


def test_command_line_help_texts_are_current():
    blocks = help_blocks()
    now = all_current_help()
    missing = [" ".join(("pkmsens",) + c) for c in now if c not in blocks]
    assert not missing, (
        f"docs/cli.md has no pasted help for: {', '.join(m + ' --help' for m in missing)}; "
        "run `python tests/python/test_docs.py --update-cli-help`"
    )
    gone = [" ".join(("pkmsens",) + c) for c in blocks if c not in now]
    assert not gone, f"docs/cli.md shows the help of commands that no longer exist: {gone}"
    stale = []
    for key, block in blocks.items():
        shown = block.code.split("\n", 1)[1]
        if shown != now[key]:
            diff = "".join(
                difflib.unified_diff(shown.splitlines(True), now[key].splitlines(True), "docs/cli.md", "current --help")
            )
            stale.append(f"{block.where}: `pkmsens {' '.join(key)} --help` is stale:\n{diff}")
    assert not stale, "\n".join(stale) + "\nrun `python tests/python/test_docs.py --update-cli-help`"


def update_cli_help() -> None:
    """Rewrites the pasted help texts of docs/cli.md with the current ones; the help of a command
    that has none yet is appended at the end of the page."""
    text = CLI_PAGE.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    now = all_current_help()
    blocks = help_blocks()
    for key, block in sorted(blocks.items(), key=lambda kv: -kv[1].line):
        if key not in now:
            continue
        start = block.line  # index of the line after the fence
        end = start + len(block.code.splitlines())
        lines[start:end] = [f"$ {shlex.join(('pkmsens',) + key + ('--help',))}\n"] + now[key].splitlines(True)
    text = "".join(lines)
    for key in now:
        if key not in blocks:
            text = text.rstrip("\n") + (
                f"\n\n```text\n$ {shlex.join(('pkmsens',) + key + ('--help',))}\n{now[key]}```\n"
            )
    CLI_PAGE.write_text(text, encoding="utf-8")


# ---- the mathematical reference ----------------------------------------------------------------
def math_anchors() -> set[str]:
    """The ids of docs/math.md: explicit {#id} attributes of headings (attr_list)."""
    return set(re.findall(r"^#{1,6} .*\{#([a-z0-9-]+)\}\s*$", MATH.read_text(encoding="utf-8"), re.M))


def test_math_reference_has_every_stable_anchor():
    missing = [a for a in STABLE_ANCHORS if a not in math_anchors()]
    assert not missing, f"docs/math.md lost the anchors {missing} (code cites them)"


def tracked_files() -> list[pathlib.Path]:
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        files = [ROOT / f for f in out.split("\0") if f]
    except (OSError, subprocess.CalledProcessError):  # not a git checkout (an sdist): every file
        files = [p for p in ROOT.rglob("*") if p.is_file() and ".git" not in p.parts]
    # new files not yet committed count too (--others), ignored ones (build/, .venv/) do not
    return [
        p
        for p in files
        if p.is_file() and not any(part in {".venv", "build", "report"} for part in p.relative_to(ROOT).parts[:1])
    ]


def test_every_cited_math_anchor_exists():
    anchors = math_anchors()
    cite = re.compile(r"docs/math\.md#([A-Za-z0-9_-]+)")
    bad = []
    for path in tracked_files():
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        for m in cite.finditer(text):
            if m.group(1) not in anchors:
                line = text.count("\n", 0, m.start()) + 1
                bad.append(f"{path.relative_to(ROOT)}:{line}: docs/math.md#{m.group(1)}")
    assert not bad, (
        "these citations name anchors docs/math.md does not have (add the section, "
        "or cite an existing one):\n" + "\n".join(bad)
    )


def math_sections() -> list[tuple[str, int, list[str]]]:
    """The `## ` and `### ` sections of docs/math.md: (heading, its line, the paragraphs of its text
    up to the next such heading, each with its lines joined by single spaces). A heading or a blank
    line inside a fenced code block is text of the block."""
    sections: list[tuple[str, int, list[list[str]]]] = []
    fence = False
    for k, line in enumerate(MATH.read_text(encoding="utf-8").splitlines()):
        if line.startswith(("```", "~~~")):
            fence = not fence
        elif not fence and re.match(r"^#{2,3} ", line):
            sections.append((line.strip(), k + 1, [[]]))
            continue
        if not sections:
            continue  # the page's introduction
        paragraphs = sections[-1][2]
        if fence or line.strip():
            paragraphs[-1].append(line.strip())
        elif paragraphs[-1]:
            paragraphs.append([])
    return [(h, n, [re.sub(r"\s+", " ", " ".join(p)) for p in ps if p]) for h, n, ps in sections]


IMPLEMENTED, TESTED = "Implemented in ", " · Tested in "


def named_paths(text: str) -> list[str]:
    """The backticked tokens of text that look like paths: a "/" and a file extension, or a final "/"."""
    return [t for t in re.findall(r"`([^`\s]+)`", text) if re.search(r"/[^/]*\.[A-Za-z0-9]+$|/$", t)]


def test_math_sections_name_their_code_and_tests():
    """Every section of docs/math.md ends with the paragraph "Implemented in `path`, ... (`function`)
    · Tested in `tests/...`, ... (what the test compares against)". Every path it names is a file
    (or, ending with "/", a folder) of the repository; the code part names one at least, the test
    part one test under tests/ at least."""
    sections = math_sections()
    found = {m.group(1) for h, _, _ in sections if (m := re.search(r"\{#([a-z0-9-]+)\}\s*$", h))}
    assert set(STABLE_ANCHORS) <= found, f"the sections of docs/math.md were not found: {set(STABLE_ANCHORS) - found}"
    files = {p.relative_to(ROOT).as_posix() for p in tracked_files()}

    def exists(path: str) -> bool:
        return any(f.startswith(path) for f in files) if path.endswith("/") else path in files

    problems = []
    for heading, line, paragraphs in sections:
        where = f"docs/math.md:{line} ({heading})"
        marked = [k for k, p in enumerate(paragraphs) if p.startswith(IMPLEMENTED) and TESTED in p]
        if not marked:
            problems.append(f"{where}: no paragraph 'Implemented in `...` · Tested in `tests/...`'")
            continue
        if marked[-1] != len(paragraphs) - 1:
            problems.append(f"{where}: the 'Implemented in ... · Tested in ...' line is not the section's end")
        code, tests = paragraphs[marked[-1]].split(TESTED, 1)
        missing = [p for p in named_paths(code) + named_paths(tests) if not exists(p)]
        if missing:
            problems.append(f"{where}: names files the repository does not have: {missing}")
        if not named_paths(code):
            problems.append(f"{where}: 'Implemented in' names no file")
        if not any(p.startswith("tests/") for p in named_paths(tests)):
            problems.append(f"{where}: 'Tested in' names no test under tests/")
    assert not problems, "docs/math.md: sections whose code and tests are not named:\n" + "\n".join(problems)


def test_no_spec_citations_in_the_pages():
    """SPEC is not in the repository: the pages cite docs/math.md instead."""
    bad = [
        f"{p.relative_to(ROOT)}:{k + 1}"
        for p in PAGES
        for k, line in enumerate(p.read_text(encoding="utf-8").splitlines())
        if re.search(r"\bSPEC\b", line)
    ]
    assert not bad, f"pages cite SPEC (not in the repository): {bad}"


# ---- API reference -----------------------------------------------------------------------------
def python_api() -> str:
    return API_PY.read_text(encoding="utf-8")


def cpp_api() -> str:
    return API_CPP.read_text(encoding="utf-8")


def mentioned(name: str, text: str | None = None) -> bool:
    """name appears in backticks in the Python API reference, alone or qualified (`pkmsens.X`,
    `m.X`, `X(...)`, `r.X`)."""
    text = python_api() if text is None else text
    return re.search(rf"`(?:[\w.]*\.)?{re.escape(name)}(?![\w])", text) is not None


def test_api_reference_names_every_public_name():
    missing = [n for n in pkmsens.__all__ if not mentioned(n)]
    assert not missing, f"docs/api/python.md does not mention pkmsens.{', pkmsens.'.join(missing)}"


def test_public_names_have_docstrings():
    """The generated reference (docs/api/reference.md) shows the docstrings: none may be empty."""
    missing = [
        n
        for n in pkmsens.__all__
        if (inspect.isclass(getattr(pkmsens, n)) or callable(getattr(pkmsens, n)))
        and not (inspect.getdoc(getattr(pkmsens, n)) or "").strip()
    ]
    assert not missing, f"public names without a docstring: {missing}"


def public(obj) -> list[str]:
    return [n for n in dir(obj) if not n.startswith("_")]


def test_api_reference_names_every_attribute():
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances()
    r = m.monte_carlo(m.O, tol, n=1000)
    names = {
        "Machine": public(pkmsens.Machine) + list(m.dimensions) + list(m.points),
        "DvmResult": [f.name for f in dataclasses.fields(pkmsens.DvmResult)],
        "WorstCase": [f.name for f in dataclasses.fields(pkmsens.WorstCase)],
        "Tolerances": public(tol),
        "MonteCarloResult": public(r),
        "machines()": list(pkmsens.machines()[0])
        + list(pkmsens.machines()[0]["workspace"])
        + list(pkmsens.machines()[0]["dimensions"][0]),
    }
    missing = [f"{owner}.{n}" for owner, ns in names.items() for n in ns if not mentioned(n)]
    assert not missing, f"docs/api/python.md does not mention: {', '.join(missing)}"


def shown_signatures() -> dict[str, str]:
    """`prefix.name(args)` in backticks -> args: the first full signature shown per name (a
    cross-reference written `m.name(...)` shows none)."""
    out: dict[str, str] = {}
    for m in re.finditer(r"`(?:pkmsens|m)\.(\w+)\(([^`]*)\)`", python_api()):
        if m.group(2).strip() != "...":
            out.setdefault(m.group(1), m.group(2))
    return out


def parse_args(text: str) -> list[tuple[str, object]]:
    """'p, tol, n=1_000_000, **dims' -> [('p', EMPTY), ('tol', EMPTY), ('n', 1000000), ('**dims', EMPTY)]."""
    call = ast.parse(f"f({text.replace('**', '__star2__=').replace('*', '')})", mode="eval").body
    out = [(a.id, inspect.Parameter.empty) for a in call.args]
    for kw in call.keywords:
        if kw.arg == "__star2__":
            out.append(("**" + ast.unparse(kw.value), inspect.Parameter.empty))
        else:
            out.append((kw.arg, _literal(kw.value)))
    return out


def _literal(node: ast.AST) -> object:
    """A default shown in the reference: a literal, or np.deg2rad(<literal>) (no eval)."""
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == "deg2rad"
        and isinstance(node.func.value, ast.Name)
        and node.func.value.id == "np"
        and len(node.args) == 1
    ):
        return float(np.deg2rad(ast.literal_eval(node.args[0])))
    return ast.literal_eval(node)


def real_args(fn) -> list[tuple[str, object]]:
    out = []
    for p in inspect.signature(fn).parameters.values():
        if p.name == "self":
            continue
        name = "**" + p.name if p.kind is p.VAR_KEYWORD else p.name
        out.append((name, p.default))
    return out


def test_api_reference_signatures_are_the_real_ones():
    shown = shown_signatures()
    callables = {
        name: getattr(pkmsens.Machine, name)
        for name in public(pkmsens.Machine)
        if inspect.isfunction(getattr(pkmsens.Machine, name))
    }
    callables.update(
        {
            "Orthoglide": pkmsens.Orthoglide.__init__,
            "LinearDelta": pkmsens.LinearDelta.__init__,
            "UraneSX": pkmsens.UraneSX.__init__,
            "Triaglide": pkmsens.Triaglide.__init__,
            "InclinedDelta": pkmsens.InclinedDelta.__init__,
            "Tolerances": pkmsens.Tolerances.__init__,
            "machine": pkmsens.machine,
            "machines": pkmsens.machines,
        }
    )
    problems = []
    for name, fn in callables.items():
        if name not in shown:
            problems.append(f"{name}: no signature shown")
            continue
        doc, real = parse_args(shown[name]), real_args(fn)
        if [n for n, _ in doc] != [n for n, _ in real]:
            problems.append(f"{name}({shown[name]}): arguments {[n for n, _ in real]} expected")
            continue
        for (n, d), (_, r) in zip(doc, real):
            if d is not inspect.Parameter.empty and not (d == r or (isinstance(d, float) and np.isclose(d, r))):
                problems.append(f"{name}: default {n}={d!r}, the code has {r!r}")
    assert not problems, "docs/api/python.md signatures differ from the code:\n" + "\n".join(problems)


def test_api_reference_names_every_cpp_header():
    headers = sorted(p.relative_to(ROOT / "include").as_posix() for p in (ROOT / "include" / "pkmsens").glob("*.hpp"))
    missing = [h for h in headers if f"`{h}`" not in cpp_api()]
    assert not missing, f"docs/api/cpp.md does not describe the headers {missing}"
    umbrella = re.findall(r"#include <pkmsens/(\w+\.hpp)>", (ROOT / "include/pkmsens/pkmsens.hpp").read_text())
    sentence = re.search(r"The umbrella header\s+`pkmsens/pkmsens.hpp` includes(.*?)\.\n", cpp_api(), re.S)
    assert sentence, "docs/api/cpp.md no longer says what the umbrella header includes"
    listed = re.findall(r"`(\w+\.hpp)`", sentence.group(1))
    assert sorted(listed) == sorted(umbrella), f"the umbrella header includes {umbrella}, docs/api/cpp.md says {listed}"


def test_raw_error_figure_names_every_raw_error():
    """docs/figures/raw_errors.py (drawn at build time) writes each of the 20 raw errors of a leg,
    with its index range, and the table of docs/math.md#raw-errors lists them in the code's order."""
    import importlib.util

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = importlib.util.spec_from_file_location("raw_errors_figure", DOCS / "figures" / "raw_errors.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    fig = module.draw()
    text = " ".join(t.get_text() for t in fig.findobj(matplotlib.text.Text))
    plt.close(fig)
    per_leg = [s[:-1] for s in pkmsens.RAW_PARAMETERS[:20]]
    missing = [s for s in per_leg if not re.search(rf"\b{s}\b", text)]
    assert not missing, f"the raw-error figure does not show {missing}"
    # the table: its label column, in order, is RAW_PARAMETERS of one leg
    section = re.search(r"\{#raw-errors\}(.*?)^## ", MATH.read_text(encoding="utf-8"), re.S | re.M).group(1)
    rows = re.findall(r"^\| [\d, -]+ \| `([^`]+)` \|", section, re.M)
    assert " ".join(rows).split() == per_leg, f"docs/math.md#raw-errors lists {rows}"
    assert "figures/raw_errors.svg" in section


# ---- project files -----------------------------------------------------------------------------
def test_project_files_agree():
    """LICENSE is the license pyproject declares; CITATION.cff has the version CMake builds and the
    paper; the defects the tests cite are in CHANGELOG.md; pre-commit pins the tools of
    requirements-dev.txt."""
    import yaml  # PyYAML comes with mkdocs (requirements-dev.txt)

    license_text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert license_text.startswith("BSD 3-Clause License") and "the pkmsens developers" in license_text
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert 'license = "BSD-3-Clause"' in pyproject and 'license-files = ["LICENSE"]' in pyproject

    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    version = re.search(r"project\(pkmsens VERSION ([0-9.]+)", (ROOT / "CMakeLists.txt").read_text()).group(1)
    assert cff["version"] == version, f"CITATION.cff says {cff['version']}, CMakeLists.txt builds {version}"
    assert cff["license"] == "BSD-3-Clause"
    paper = cff["preferred-citation"]
    assert [a["family-names"] for a in paper["authors"]] == ["Caro", "Wenger", "Bennis", "Chablat"]
    assert (paper["journal"], paper["volume"], paper["issue"], paper["year"]) == (
        "ASME Journal of Mechanical Design",
        128,
        2,
        2006,
    )

    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    cited = set()
    for path in sorted((ROOT / "tests").rglob("*.py")):
        cited |= set(re.findall(r"\bKD\d+\b", path.read_text(encoding="utf-8")))
    missing = sorted(k for k in cited if not re.search(rf"^- {k}:", changelog, re.M))
    assert not missing, f"the tests cite the defects {missing}, which CHANGELOG.md does not log"

    pins = dict(re.findall(r"^([A-Za-z0-9_.-]+)==(\S+)", (ROOT / "requirements-dev.txt").read_text(), re.M))
    hooks = (ROOT / ".pre-commit-config.yaml").read_text(encoding="utf-8")
    for tool in ("ruff", "clang-format"):
        assert tool in pins, f"requirements-dev.txt does not pin {tool}"
        assert f'"{tool}=={pins[tool]}"' in hooks, f".pre-commit-config.yaml does not use {tool}=={pins[tool]}"


if __name__ == "__main__":
    if sys.argv[1:] == ["--update-cli-help"]:
        update_cli_help()
        print(f"updated {CLI_PAGE.relative_to(ROOT)}")
    else:
        sys.exit("usage: python tests/python/test_docs.py --update-cli-help   (the tests run under pytest)")
