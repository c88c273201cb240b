"""The README is true: its examples run and its references match the code.

- every ```python block runs (a fresh interpreter per block, warnings as errors); a block that is
  not meant to run is marked by a `<!-- no-run -->` line just before it (none is, today);
- every ```cpp block with a main() compiles with g++ against the library (build/cpp/libpkmsens.a
  when it is up to date, else the PKMSENS_SOURCES of CMakeLists.txt compiled here) and exits 0;
- the ```cmake snippet names the package and the exported target that CMakeLists.txt installs;
- every `pkmsens ...` (or `bash scripts/run.sh ARGS`) line of a ```sh block parses, and is run
  for real (reproduce once, with --quick into a temporary folder);
- the help texts pasted in "## Command line" are exactly the current `--help` output (80 columns),
  for the top level and every command;
- "## API reference" names every public name of pkmsens.__all__, every public attribute of the
  machine, result and tolerance classes, every key of machines(), every header of
  include/pkmsens, and the signatures it shows (argument names and defaults) are the real ones.

Takes about 20-30 s (the reproduce run about 13 s; 20 s more if the C++ library must be compiled).
"""
from __future__ import annotations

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
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import pkmsens
from pkmsens import cli

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
NO_RUN = "<!-- no-run -->"


# ---- reading the README ------------------------------------------------------------------------
@dataclasses.dataclass
class Block:
    lang: str
    line: int      # 1-based line of the opening fence
    code: str
    no_run: bool   # preceded by the NO_RUN marker
    section: str   # the enclosing "## " heading


def read_blocks(text: str) -> list[Block]:
    blocks, lines = [], text.splitlines()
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
                raise AssertionError(f"README.md:{start + 1}: unterminated code block")
            prev = next((lines[k].strip() for k in range(start - 1, -1, -1) if lines[k].strip()), "")
            blocks.append(Block(m.group(1), start + 1, "\n".join(body) + "\n", prev == NO_RUN, section))
        i += 1
    return blocks


def section(text: str, title: str) -> str:
    """The text of the '## title' section (up to the next '## ' heading)."""
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, f"README.md has no '## {title}' section"
    return m.group(1)


TEXT = README.read_text(encoding="utf-8")
BLOCKS = read_blocks(TEXT)


def blocks_of(lang: str) -> list[Block]:
    return [b for b in BLOCKS if b.lang == lang]


def ids(blocks):
    return [f"README.md:{b.line}" for b in blocks]


# ---- Python examples ---------------------------------------------------------------------------
PY_BLOCKS = blocks_of("python")


def test_readme_has_python_examples():
    assert len(PY_BLOCKS) >= 3, "the README's Python examples went missing"


@pytest.mark.parametrize("block", PY_BLOCKS, ids=ids(PY_BLOCKS))
def test_python_block_runs(block, tmp_path):
    if block.no_run:
        pytest.skip(f"marked {NO_RUN}")
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-W", "error", "-c", block.code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, (f"the ```python block at README.md:{block.line} ({block.section}) "
                                 f"failed:\n{out.stderr}")


# ---- C++ examples ------------------------------------------------------------------------------
CPP_BLOCKS = [b for b in blocks_of("cpp") if re.search(r"\bint\s+main\s*\(", b.code)]
CXX = os.environ.get("CXX", "g++")
INCLUDES = ["-I", str(ROOT / "include"), "-I", str(ROOT / "generated"), "-I", "/usr/include/eigen3"]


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
    newest = max(p.stat().st_mtime for p in inputs)
    if lib.is_file() and lib.stat().st_mtime >= newest:
        flags = ["-fsanitize=address,undefined"] if sanitized_build(lib.parent) else []
        return [str(lib)], flags, f"linked against {lib}"
    out = tmp_path_factory.mktemp("pkmsens_lib")

    def compile_one(src: pathlib.Path) -> pathlib.Path:
        obj = out / (src.stem + ".o")
        r = subprocess.run([CXX, "-std=c++17", "-O1", "-DNDEBUG", *INCLUDES, "-c", str(src), "-o", str(obj)],
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, f"compiling {src.relative_to(ROOT)} failed:\n{r.stderr}"
        return obj

    with ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1))) as pool:
        objects = list(pool.map(compile_one, sources))
    reason = "missing" if not lib.is_file() else "older than the sources"
    return [str(o) for o in objects], [], f"compiled from PKMSENS_SOURCES ({lib} {reason})"


def test_readme_has_cpp_example():
    assert CPP_BLOCKS, "the README's C++ example went missing"


@pytest.mark.parametrize("block", CPP_BLOCKS, ids=ids(CPP_BLOCKS))
def test_cpp_block_compiles_and_runs(block, cpp_library, tmp_path):
    if block.no_run:
        pytest.skip(f"marked {NO_RUN}")
    link, flags, how = cpp_library
    src, exe = tmp_path / "example.cpp", tmp_path / "example"
    src.write_text(block.code)
    r = subprocess.run([CXX, "-std=c++17", "-O1", "-Wall", "-Wextra", *flags, *INCLUDES, str(src), *link,
                        "-pthread", "-o", str(exe)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"the ```cpp block at README.md:{block.line} does not compile ({how}):\n{r.stderr}"
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (f"the ```cpp block at README.md:{block.line} exits with {run.returncode} ({how}):\n"
                                 f"{run.stdout}{run.stderr}")


def test_cmake_snippet_matches_the_installed_package():
    snippets = blocks_of("cmake")
    assert snippets, "the README's CMake snippet went missing"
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
        assert project in packages, f"README.md:{b.line}: find_package({project}) expected, got {packages}"
        linked = [t for args in re.findall(r"target_link_libraries\(([^)]*)\)", b.code)
                  for t in args.split()[1:] if t not in ("PRIVATE", "PUBLIC", "INTERFACE")]
        ours = [t for t in linked if t.startswith(project)]
        assert ours and all(t == installed for t in ours), \
            f"README.md:{b.line}: links {ours}, but CMakeLists.txt installs {installed}"


# ---- command lines -----------------------------------------------------------------------------
def sh_commands() -> list[tuple[int, list[str]]]:
    """(README line, argv of pkmsens) of every `pkmsens ARGS` or `bash scripts/run.sh ARGS` line
    of the ```sh blocks."""
    found = []
    for b in blocks_of("sh"):
        for k, line in enumerate(b.code.splitlines()):
            words = shlex.split(line, comments=True)
            if words[:1] == ["$"]:
                words = words[1:]
            if words[:1] == ["pkmsens"]:
                found.append((b.line + 1 + k, words[1:]))
            elif words[:2] == ["bash", "scripts/run.sh"] and len(words) > 2:
                found.append((b.line + 1 + k, words[2:]))
    return found


def test_scripts_in_sh_blocks_exist():
    for b in blocks_of("sh"):
        for line in b.code.splitlines():
            for script in re.findall(r"\bbash\s+(\S+\.sh)\b", line):
                assert (ROOT / script).is_file(), f"README.md:{b.line}: {script} does not exist"


def test_cli_commands_in_sh_blocks(tmp_path):
    commands = sh_commands()
    assert any(argv[:1] == ["sensitivity"] for _, argv in commands), "no pkmsens command shown in a ```sh block"
    parser = cli.build_parser()
    reproduced = False
    for line, argv in commands:
        try:
            parser.parse_args(argv)
        except SystemExit as exc:
            raise AssertionError(f"README.md:{line}: `pkmsens {shlex.join(argv)}` does not parse") from exc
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
        r = subprocess.run([sys.executable, "-m", "pkmsens", *argv], cwd=tmp_path, capture_output=True,
                           text=True, timeout=600, env=dict(os.environ, MPLBACKEND="Agg"))
        assert r.returncode == 0 and r.stdout.strip(), \
            f"README.md:{line}: `pkmsens {shlex.join(argv)}` failed ({r.returncode}):\n{r.stderr}"
        if argv[0] == "reproduce":
            assert (tmp_path / "report" / "index.html").is_file(), "reproduce wrote no index.html"


def help_blocks() -> dict[tuple[str, ...], Block]:
    out = {}
    for b in BLOCKS:
        first = b.code.split("\n", 1)[0]
        if b.section == "Command line" and first.startswith("$ pkmsens") and first.endswith("--help"):
            out[tuple(shlex.split(first)[1:-1])] = b
    return out


def current_help(args: tuple[str, ...]) -> str:
    env = dict(os.environ, COLUMNS="80", LINES="24")
    r = subprocess.run([sys.executable, "-m", "pkmsens", *args, "--help"], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_command_line_help_texts_are_current():
    blocks = help_blocks()
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    wanted = [("pkmsens",)] + [("pkmsens", name) for name in sub.choices]
    missing = [" ".join(w) for w in wanted if w not in blocks]
    assert not missing, f"'## Command line' has no pasted help for: {', '.join(m + ' --help' for m in missing)}"
    stale = []
    for key, block in blocks.items():
        shown = block.code.split("\n", 1)[1]
        now = current_help(key[1:])
        if shown != now:
            diff = "".join(difflib.unified_diff(shown.splitlines(True), now.splitlines(True),
                                                "README.md", "current --help"))
            stale.append(f"README.md:{block.line}: `{' '.join(key)} --help` is stale:\n{diff}")
    assert not stale, ("\n".join(stale) + "\nupdate the block with the output of "
                       "`COLUMNS=80 python -m pkmsens ... --help`")


# ---- API reference -----------------------------------------------------------------------------
API = section(TEXT, "API reference")


def python_api() -> str:
    """The Python part of the API reference (up to its '### C++' subsection)."""
    return re.split(r"^### C\+\+", API, maxsplit=1, flags=re.M)[0]


def cpp_api() -> str:
    parts = re.split(r"^### C\+\+", API, maxsplit=1, flags=re.M)
    assert len(parts) == 2, "'## API reference' has no '### C++' subsection"
    return parts[1]


def mentioned(name: str, text: str | None = None) -> bool:
    """name appears in backticks in the Python API reference, alone or qualified (`pkmsens.X`,
    `m.X`, `X(...)`, `r.X`)."""
    text = python_api() if text is None else text
    return re.search(rf"`(?:[\w.]*\.)?{re.escape(name)}(?![\w])", text) is not None


def test_api_reference_names_every_public_name():
    missing = [n for n in pkmsens.__all__ if not mentioned(n)]
    assert not missing, f"'## API reference' does not mention pkmsens.{', pkmsens.'.join(missing)}"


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
        "machines()": list(pkmsens.machines()[0]) + list(pkmsens.machines()[0]["workspace"])
                      + list(pkmsens.machines()[0]["dimensions"][0]),
    }
    missing = [f"{owner}.{n}" for owner, ns in names.items() for n in ns if not mentioned(n)]
    assert not missing, f"'## API reference' does not mention: {', '.join(missing)}"


def shown_signatures() -> dict[str, str]:
    """`prefix.name(args)` in backticks -> args."""
    return {m.group(1): m.group(2) for m in re.finditer(r"`(?:pkmsens|m)\.(\w+)\(([^`]*)\)`", python_api())}


def parse_args(text: str) -> list[tuple[str, object]]:
    """'p, tol, n=1_000_000, **dims' -> [('p', EMPTY), ('tol', EMPTY), ('n', 1000000), ('**dims', EMPTY)]."""
    call = ast.parse(f"f({text.replace('**', '__star2__=').replace('*', '')})", mode="eval").body
    out = [(a.id, inspect.Parameter.empty) for a in call.args]
    for kw in call.keywords:
        if kw.arg == "__star2__":
            out.append(("**" + ast.unparse(kw.value), inspect.Parameter.empty))
        else:
            out.append((kw.arg, eval(compile(ast.Expression(kw.value), "README", "eval"), {"np": np})))
    return out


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
    callables = {name: getattr(pkmsens.Machine, name) for name in public(pkmsens.Machine)
                 if inspect.isfunction(getattr(pkmsens.Machine, name))}
    callables.update({"Orthoglide": pkmsens.Orthoglide.__init__, "LinearDelta": pkmsens.LinearDelta.__init__,
                      "Tolerances": pkmsens.Tolerances.__init__, "machine": pkmsens.machine,
                      "machines": pkmsens.machines})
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
    assert not problems, "'## API reference' signatures differ from the code:\n" + "\n".join(problems)


def test_api_reference_names_every_cpp_header():
    headers = sorted(p.name for p in (ROOT / "include" / "pkmsens").glob("*.hpp"))
    missing = [h for h in headers if f"`pkmsens/{h}`" not in cpp_api()]
    assert not missing, f"'## API reference' does not describe the headers {missing}"
    umbrella = re.findall(r"#include <pkmsens/(\w+\.hpp)>", (ROOT / "include/pkmsens/pkmsens.hpp").read_text())
    sentence = re.search(r"The umbrella header\s+`pkmsens/pkmsens.hpp` includes(.*?)\.\n", cpp_api(), re.S)
    assert sentence, "the API reference no longer says what the umbrella header includes"
    listed = re.findall(r"`(\w+\.hpp)`", sentence.group(1))
    assert sorted(listed) == sorted(umbrella), f"the umbrella header includes {umbrella}, the README says {listed}"
