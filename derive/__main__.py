"""python -m derive: regenerate generated/pkmsens/gen from machines/*.toml.

python -m derive                 regenerate every machine into generated/pkmsens/gen
python -m derive --check         regenerate into a temporary folder and diff (exit 1 if stale)
python -m derive --out DIR       write elsewhere
python -m derive --machines a.toml b.toml   only these machine files
"""

from __future__ import annotations

import argparse
import difflib
import sys
import tempfile
import time
from pathlib import Path

from . import emit, expr, machine

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "generated" / "pkmsens" / "gen"
DEFAULT_MACHINES = ROOT / "machines"
# The core's interface header, rendered from the same function list as the machine headers;
# written and checked with the default output folder only.
INTERFACE = ROOT / "include" / "pkmsens" / "machine_code.hpp"


def _registry_machines(files, out: Path):
    """The machines the registry lists: the given files, plus, when writing to the default
    folder, every other file of machines/ (so deriving one machine keeps the others built)."""
    files = [Path(f) for f in files]
    if out.resolve() == DEFAULT_OUT.resolve():
        given = {f.resolve() for f in files}
        files = files + [f for f in machine.machine_files(DEFAULT_MACHINES) if f.resolve() not in given]
    return files


def is_generated(path: Path) -> bool:
    """Whether a file was written by derive (its banner names the generator)."""
    try:
        with open(path, "rb") as f:
            return emit.GENERATOR.encode() in f.read(400)
    except OSError:
        return False


def _write(target: Path, text: str):
    if target.exists() and not is_generated(target):
        raise machine.MachineFileError(f"{target}: exists and was not written by derive; refusing to overwrite it")
    target.write_text(text)


DERIVE_TIME_LIMIT = 600.0  # seconds per machine (deriving one takes 5-10 s)


def generate(files, out: Path, verbose=True, time_limit: float = DERIVE_TIME_LIMIT) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    machines = [machine.load(f) for f in files]
    listed = [
        machine.load(f) if Path(f) not in files else machines[files.index(f)] for f in _registry_machines(files, out)
    ]
    for attr, what in (("name", "machine.name"), ("class_name", "machine.class_name")):
        values = [getattr(m, attr) for m in listed]
        dup = {n for n in values if values.count(n) > 1}
        if dup:
            raise machine.MachineFileError(f"{what} used by more than one machine file: {sorted(dup)}")
    written = []
    for m, f in zip(machines, files):
        try:
            source = Path(f).resolve().relative_to(ROOT).as_posix()
        except ValueError:
            source = Path(f).name
        try:
            with expr.time_limit(time_limit):
                text, stats = emit.machine_header(m, source)
        except expr.Timeout:
            raise machine.MachineFileError(
                f"{machine.printable(f)}: [machine] deriving the models took longer "
                f"than {time_limit:g} s; simplify the machine's expressions"
            ) from None
        except (RecursionError, MemoryError, ArithmeticError, TypeError, ValueError) as exc:
            if isinstance(exc, machine.MachineFileError):
                raise
            raise machine.MachineFileError(
                f"{machine.printable(f)}: [machine] the models cannot be derived "
                f"({type(exc).__name__}: {machine.printable(exc)})"
            ) from None
        target = out / f"{m.name}.hpp"
        _write(target, text)
        written.append(target)
        if verbose:
            ops = sum(stats["ops"].values())
            print(
                f"{m.name}: {stats['seconds']:.1f} s, {stats['bytes'] / 1024:.0f} KiB, "
                f"{ops} operations ({', '.join(f'{k} {v}' for k, v in stats['ops'].items())})"
            )
    target = out / "machines.hpp"
    _write(target, emit.registry_header(sorted(listed, key=lambda m: m.name)))
    written.append(target)
    if out.resolve() == DEFAULT_OUT.resolve():
        _write(INTERFACE, emit.interface_header())
    # Headers of machines that no longer exist are removed (only generated ones).
    keep = {f"{m.name}.hpp" for m in listed} | {"machines.hpp"}
    for old in out.glob("*.hpp"):
        if old.name not in keep and is_generated(old):
            old.unlink()
    return written


def check(files, committed: Path) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        fresh = generate(_registry_machines(files, committed), Path(tmp), verbose=False)
        fresh_names = {p.name for p in fresh}
        # Hand-written headers that may sit beside the generated ones are not derive's business.
        old_names = {p.name for p in committed.glob("*.hpp") if is_generated(p)} if committed.exists() else set()
        stale = False
        for name in sorted(fresh_names | old_names):
            new = (Path(tmp) / name).read_text() if name in fresh_names else ""
            old = (committed / name).read_text() if name in old_names else ""
            if new != old:
                stale = True
                sys.stdout.writelines(
                    difflib.unified_diff(
                        old.splitlines(True), new.splitlines(True), f"committed/{name}", f"regenerated/{name}", n=2
                    )
                )
    if committed.resolve() == DEFAULT_OUT.resolve():
        new, old = emit.interface_header(), INTERFACE.read_text() if INTERFACE.exists() else ""
        if new != old:
            stale = True
            sys.stdout.writelines(
                difflib.unified_diff(
                    old.splitlines(True),
                    new.splitlines(True),
                    f"committed/{INTERFACE.name}",
                    f"regenerated/{INTERFACE.name}",
                    n=2,
                )
            )
    if stale:
        print(f"\n{committed} is stale: run `python -m derive` from the repository root and commit.")
        return 1
    print(f"{committed} is up to date.")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m derive", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--machines", nargs="*", type=Path, help="machine files (default: every machines/*.toml)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    ap.add_argument(
        "--check", action="store_true", help="regenerate into a temporary folder and fail with a diff if --out differs"
    )
    args = ap.parse_args(argv)
    files = [Path(f) for f in (args.machines or machine.machine_files(DEFAULT_MACHINES))]
    if not files:
        ap.error("no machine files found")
    try:
        if args.check:
            return check(files, args.out)
        t0 = time.perf_counter()
        generate(files, args.out)
        print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")
    except machine.MachineFileError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except emit.ToolError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # the output folder cannot be written
        print(f"error: {machine.printable(exc)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
