"""Smoke test of an installed pkmsens wheel in a fresh environment (run by scripts/package.sh).

    python smoke.py WHEEL SOURCE_ROOT

Checks the wheel (manylinux tag, LICENSE, license expression, numpy as the only unconditional
dependency, the extras), that the core works with numpy alone (no matplotlib, tqdm, pandas or
dask installed, none imported), and a few numbers against independent facts: the paper's
linkage sensitivities at Q2 and the closed-form probability against a Monte Carlo estimate.
"""

from __future__ import annotations

import email
import importlib.util
import os
import pathlib
import pickle
import re
import subprocess
import sys
import zipfile

wheel, root = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
failures = []


def check(ok: bool, what: str) -> None:
    print(("ok      " if ok else "FAILED  ") + what)
    if not ok:
        failures.append(what)


# ---- the wheel itself ----
if sys.platform.startswith("linux"):
    check(
        re.search(r"-manylinux_\d+_\d+_x86_64|-manylinux_\d+_\d+_\w+", wheel.name) is not None,
        f"wheel has a manylinux tag: {wheel.name}",
    )
version = re.search(r"project\(pkmsens VERSION ([0-9.]+)", (root / "CMakeLists.txt").read_text()).group(1)
check(wheel.name.startswith(f"pkmsens-{version}-"), f"wheel version is the project's ({version})")
with zipfile.ZipFile(wheel) as z:
    names = z.namelist()
    meta_name = next(n for n in names if n.endswith(".dist-info/METADATA"))
    meta = email.message_from_bytes(z.read(meta_name))
    licenses = [n for n in names if ".dist-info/licenses/" in n]
    check(any(n.endswith("licenses/LICENSE") for n in licenses), f"LICENSE in the wheel ({licenses})")
    if licenses:
        text = z.read(next(n for n in licenses if n.endswith("LICENSE"))).decode()
        check(text == (root / "LICENSE").read_text(), "the wheel's LICENSE is the repository's")
        check("Redistribution and use in source and binary forms" in text, "LICENSE is the BSD text")
check(
    any(n.endswith("pkmsens/klipper_extras/pkmsens_correction.py") for n in names),
    "the Klipper extras module's source is in the wheel (pkmsens.klipper.write_module copies it)",
)
check(float(meta["Metadata-Version"]) >= 2.4, f"Metadata-Version >= 2.4 (got {meta['Metadata-Version']})")
check(meta["License-Expression"] == "BSD-3-Clause", f"License-Expression: {meta['License-Expression']}")
check(meta.get("License") is None, "no legacy License field")
check(meta.get_all("License-File") == ["LICENSE"], f"License-File: {meta.get_all('License-File')}")
reqs = meta.get_all("Requires-Dist") or []
core = [r for r in reqs if "extra ==" not in r and "python_version" not in r]
check(len(core) == 1 and core[0].startswith("numpy"), f"the only unconditional dependency is numpy: {core}")
by_version = [r for r in reqs if "extra ==" not in r and "python_version" in r]
check(
    all(r.startswith("tomli") and '< "3.11"' in r for r in by_version),
    f"the only dependency by Python version is tomli before 3.11 (tomllib): {by_version}",
)
extras = set(meta.get_all("Provides-Extra") or [])
check({"report", "dask", "pandas"} <= extras, f"extras report, dask, pandas: {sorted(extras)}")


def extra(name):
    return sorted(re.split(r"[ ;<>=!~\[]", r, maxsplit=1)[0] for r in reqs if f'extra == "{name}"' in r)


check({"matplotlib", "tqdm"} <= set(extra("report")), f"pkmsens[report] has matplotlib and tqdm: {extra('report')}")
check(extra("synthesis") == ["scipy"], f"pkmsens[synthesis]: {extra('synthesis')}")
check(extra("dask") == ["dask", "distributed"], f"pkmsens[dask]: {extra('dask')}")
check(extra("pandas") == ["pandas"], f"pkmsens[pandas]: {extra('pandas')}")
check(bool(meta.get_all("Classifier")) and bool(meta.get("Keywords")), "classifiers and keywords")
urls = dict(u.split(", ", 1) for u in meta.get_all("Project-URL") or [])
check({"Homepage", "Repository", "Documentation", "Issues"} <= set(urls), f"project URLs: {sorted(urls)}")
so = [n for n in names if re.search(r"pkmsens/_core.*\.so$", n)]
check(len(so) == 1, f"the compiled module is in the wheel: {so}")

# ---- the installed package, with numpy only ----
for mod in ("matplotlib", "tqdm", "pandas", "dask", "distributed"):
    check(importlib.util.find_spec(mod) is None, f"{mod} is not installed in the fresh environment")
import numpy as np  # noqa: E402

import pkmsens  # noqa: E402

check(pkmsens.__version__ == version, f"pkmsens.__version__ == {version}")
check(
    pathlib.Path(pkmsens.__file__).resolve().parents[1] != root / "python",
    f"pkmsens is imported from the installed wheel ({pkmsens.__file__})",
)
m = pkmsens.Orthoglide()
C = m.linkage_sensitivity(m.Q2)
col = list(pkmsens.LINKAGE_PARAMETERS).index("L1")
# The paper's values at Q2 (dp_x/dL1 = 1.837, |dp/dL1| = 2.031) and p_x / p_y / p_z of a leg:
check(
    round(C[0, col], 3) == 1.837 and round(float(np.linalg.norm(C[:, col])), 3) == 2.031,
    f"linkage sensitivity at Q2: dp_x/dL1 = {C[0, col]:.4f}, |dp/dL1| = {np.linalg.norm(C[:, col]):.4f}",
)
tol = pkmsens.Tolerances(length=0.05, angle=np.deg2rad(0.03))
pp, po = m.probability(m.Q2, tol)
mc = m.monte_carlo(m.Q2, tol, n=200_000, seed=1, threads=1)
check(
    abs(mc.p_position - pp) < 5 * mc.se_position and abs(mc.p_orientation - po) < 5 * mc.se_orientation,
    f"Monte Carlo {mc.p_position:.4f} / {mc.p_orientation:.4f} vs closed form {pp:.4f} / {po:.4f}",
)
m2 = pickle.loads(pickle.dumps(pkmsens.Orthoglide(L=300.0)))
check(m2.dimensions == pkmsens.Orthoglide(L=300.0).dimensions, "a machine pickles")
for mod in ("matplotlib", "tqdm", "pandas", "dask"):
    check(mod not in sys.modules, f"importing and using pkmsens imports no {mod}")
out = subprocess.run(
    [str(pathlib.Path(sys.executable).parent / "pkmsens"), "--version"], capture_output=True, text=True
)
check(out.returncode == 0 and out.stdout.strip() == f"pkmsens {version}", f"pkmsens --version: {out.stdout.strip()!r}")
out = subprocess.run(
    [str(pathlib.Path(sys.executable).parent / "pkmsens"), "sensitivity", "--pose", "Q2", "--json"],
    capture_output=True,
    text=True,
)
check(out.returncode == 0 and '"linkage_sensitivity"' in out.stdout, "pkmsens sensitivity --json without the extras")

# ---- C++ users of the wheel: find_package(pkmsens) and pkg-config from the installed package ----
prefix = pathlib.Path(pkmsens.get_prefix())
check((prefix / "include" / "pkmsens" / "pkmsens.hpp").is_file(), f"the wheel carries the public headers ({prefix})")
check(not (prefix / "include" / "pkmsens" / "detail").exists(), "the wheel carries no private header")
check(any(prefix.glob("lib*/libpkmsens.a")), "the wheel carries the static library")
check(any(prefix.glob("lib*/pkgconfig/pkmsens.pc")), "the wheel carries the pkg-config file")
build = pathlib.Path.cwd() / "wheel-consumer"
cfg = subprocess.run(
    ["cmake", "-S", str(root / "tests" / "consumer"), "-B", str(build), f"-DCMAKE_PREFIX_PATH={prefix}",
     "-DCMAKE_BUILD_TYPE=Release"],
    capture_output=True, text=True,
)  # fmt: skip
ok = cfg.returncode == 0
# Eigen is the C++ user's dependency: where the test machine has none (a release runner), the build
# is not tried unless it is required (scripts/package.sh requires it).
no_eigen = not ok and "Eigen3" in cfg.stdout + cfg.stderr and os.environ.get("PKMSENS_SMOKE_REQUIRE_CPP") != "1"
if no_eigen:
    print("skipped: the C++ consumer build (no Eigen on this machine)")
    ok = True
elif ok:
    made = subprocess.run(["cmake", "--build", str(build), "-j", "2"], capture_output=True, text=True)
    ok = made.returncode == 0
    run = subprocess.run([str(build / "consumer")], capture_output=True, text=True) if ok else None
    ok = ok and run.returncode == 0
    print((cfg.stdout + cfg.stderr)[-300:] if not ok else "")
else:
    print(cfg.stdout[-2000:] + cfg.stderr[-2000:])
check(
    ok,
    f"a C++ program builds with find_package(pkmsens) from the wheel (pkmsens_DIR {pkmsens.get_cmake_dir()}) and runs",
)

print(f"{len(failures)} failed" if failures else "smoke test: all checks passed")
sys.exit(1 if failures else 0)
