"""The calibration study report (``pkmsens calibration-study``): an HTML and a Markdown page
with figures and CSV data, from pkmsens.calibration_study (docs/math.md#calibration)."""
from __future__ import annotations

import json
import os
import sys

import numpy as np

from .._files import OutputError, OutputFolder, WriteResult, check_files, write_files
from .output import _describe, jsonable
from .page import Figure, Section, Table, render_html, render_markdown


def _figures_orthoglide(out, s):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    order = np.argsort(s["position_before"])
    ax[0].semilogy(s["position_before"][order], label="nominal commands", lw=1.5)
    ax[0].semilogy(s["position_after"][order], ".", ms=3, label="compensated (calibrated IK)")
    ax[0].axhline(s["noise"], color="k", ls=":", label="noise sigma (5 um)")
    ax[0].set_xlabel("grid point of C_u (sorted by error before)")
    ax[0].set_ylabel("|dp| (mm)")
    ax[0].set_title("Position error over C_u")
    ax[0].legend(fontsize=8)
    ax[1].plot(np.rad2deg(s["orientation_before"][order]), label="nominal commands", lw=1.5)
    ax[1].plot(np.rad2deg(s["orientation_after"][order]), ".", ms=3, label="compensated")
    ax[1].set_xlabel("grid point of C_u")
    ax[1].set_ylabel("|dtheta| (deg)")
    ax[1].set_title("Orientation error: unchanged")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "calib_orthoglide.png"), dpi=110)
    plt.close(fig)


def _figures_printer(out, s):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    last = s["last"]
    pts = last["points"]
    maps = [("before (nominal firmware)", last["before"]), ("firmware 9-parameter fit", last["fw9"].residual_map[1]),
            ("pkmsens MAP calibration", last["ours"])]
    heights = s["heights"]
    fig, axes = plt.subplots(len(heights), 3, figsize=(11, 3.4 * len(heights)), squeeze=False)
    vmax = max(np.linalg.norm(mp, axis=1).max() for _, mp in maps)
    for r, z in enumerate(heights):
        sel = np.isclose(pts[:, 2], z)
        for c, (title, mp) in enumerate(maps):
            ax = axes[r, c]
            sc = ax.scatter(pts[sel, 0], pts[sel, 1], c=np.linalg.norm(mp[sel], axis=1), vmin=0, vmax=vmax, s=40,
                            cmap="viridis")
            ax.set_aspect("equal")
            ax.set_title(f"{title}, z = {z:g} mm", fontsize=9)
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            fig.colorbar(sc, ax=ax, label="|dp| (mm)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "calib_printer_maps.png"), dpi=100)
    plt.close(fig)


def build(out, quick: bool = False, seed: int = 0, force: bool = False) -> dict:
    """Run both studies, write calibration.html / calibration.md, figures and data into the folder
    out under the output policy (pkmsens._files.OutputFolder: built beside out and moved into
    place; an existing out that pkmsens did not write is refused, or with force moved aside)."""
    folder = out if isinstance(out, OutputFolder) else OutputFolder(out, command="calibration-study", force=force)
    root = folder.open()
    try:
        summary = _write(os.fspath(root), quick=quick, seed=seed)
        folder.commit({"quick": bool(quick), "seed": seed})
    except BaseException:
        folder.discard()
        raise
    return summary


def _write(out: str, quick: bool, seed: int) -> dict:
    """The studies and the files of the report, into the (new, empty) folder out."""
    from .. import calibration_study as cs

    og = cs.orthoglide_study(seed=seed, k=30 if quick else 40, grid=5 if quick else 7, check_grid=4 if quick else 6)
    pr = cs.printer_study(printers=3 if quick else 20, seed=seed, bed_grid=7 if quick else 9)
    _figures_orthoglide(out, og)
    _figures_printer(out, pr)
    fit = og["fit"]
    ident = fit.identifiability
    sections = []
    s = Section("orthoglide", "(a) Orthoglide: identification and compensation")
    s.p(f"A simulated Orthoglide with raw errors drawn at the paper's tolerances (0.05 mm, 0.03 deg, normal, "
        f"3 sigma), measured at {len(og['design'].indices)} D-optimal poses (greedy + exchange over a grid of "
        f"C_u) by a position instrument with {og['noise'] * 1000:g} um noise. Identification without a prior "
        f"(Gauss-Newton on the {ident.rank} base parameters, exact Jacobian): {fit.iterations} iterations, "
        f"residual RMS {fit.rms:.3f} sigma (chi2 {fit.chi2:.1f} for {fit.dof} degrees of freedom).")
    s.p(f"Position error over C_u: RMS {cs._rms(og['position_before']):.4f} mm with the nominal commands, "
        f"{cs._rms(og['position_after']):.5f} mm after compensation (the calibrated inverse kinematics): the "
        f"noise level. Orientation error: RMS {np.rad2deg(cs._rms(og['orientation_before'])):.5f} deg before, "
        f"{np.rad2deg(cs._rms(og['orientation_after'])):.5f} deg after: a 3-DOF translational machine cannot "
        f"compensate its orientation error (the paper's conclusion, now shown).")
    s.items(ident.combinations[:12] + (["..."] if len(ident.combinations) > 12 else []))
    s.add(Figure("C1", "calib_orthoglide.png", "Orthoglide: position and orientation error before and after compensation",
                 caption="Errors at every point of a grid of C_u, sorted by the error before calibration."))
    sections.append(s)

    s = Section("printer", "(b) Delta printer: pkmsens against a firmware-style calibration")
    s.p(f"{len(pr['rms_ours'])} simulated delta printers (Anycubic Kossel Plus geometry) with errors drawn at "
        f"realistic tolerances (0.4 mm on the radius and tower positions, 0.5 mm on the endstops, 0.3 mm on the "
        f"arms, 0.25 deg of tower lean, 0.05 mm / 0.05 deg on the rest; normal, 2 sigma), probed with "
        f"{pr['noise']:g} mm noise. Firmware 6-parameter fit: 7 heights; firmware 9-parameter fit and pkmsens: "
        f"37 heights plus the 12 distances of a printed calibration object. pkmsens solves the MAP problem with "
        f"the tolerances as prior for all 60 raw errors and compensates with the calibrated inverse kinematics.")
    s.p(f"RMS 3-D position error over the bed at z = {', '.join(f'{z:g}' for z in pr['heights'])} mm, mean over "
        f"the printers: ratio pkmsens / firmware-9 = **{pr['ratio']:.3f}** (mean of the per-printer ratios "
        f"{pr['ratio_mean']:.3f}); against the 6-parameter fit of the 7 heights: "
        f"{np.mean(pr['rms_ours']) / np.mean(pr['rms_fw6']):.3f}. In these simulations the 9-parameter fit is "
        f"worse than the 6-parameter one: its three arm lengths, weakly determined by heights near the bed and "
        f"12 distances at one radius, absorb the errors the firmware does not model (tower lean, effector "
        f"joints) and carry them over the bed and up to z = 60 mm.")
    rows = [["before (nominal)", f"{np.mean(pr['rms_before']):.4f}"],
            ["firmware 6 parameters (7 heights)", f"{np.mean(pr['rms_fw6']):.4f}"],
            ["firmware 9 parameters (37 heights + 12 distances)", f"{np.mean(pr['rms_fw9']):.4f}"],
            ["pkmsens MAP (same data)", f"{np.mean(pr['rms_ours']):.4f}"]]
    s.add(Table(["calibration", "RMS 3-D error over the bed (mm)"], rows, number="C1",
                caption="Mean over the simulated printers.", data=["calib_printer.csv"]))
    proj = pr["last"]["projection"]
    s.p(f"Firmware projection of the last printer's pkmsens calibration (the 10 firmware parameters that best "
        f"reproduce it): residual error the firmware cannot represent RMS {proj.residual_rms:.4f} mm, "
        f"max {proj.residual_max:.4f} mm.")
    s.add(Figure("C2", "calib_printer_maps.png", "Delta printer: error maps over the bed",
                 caption="|dp| over the bed at each height for the last simulated printer."))
    sections.append(s)
    np.savetxt(os.path.join(out, "calib_printer.csv"),
               np.column_stack([pr["rms_before"], pr["rms_fw6"], pr["rms_fw9"], pr["rms_ours"]]), delimiter=",",
               header="rms_before_mm,rms_fw6_mm,rms_fw9_mm,rms_pkmsens_mm", comments="")
    summary = {"printer_ratio": pr["ratio"], "printer_ratio_mean": pr["ratio_mean"],
               "printer_ratio_fw6": float(np.mean(pr["rms_ours"]) / np.mean(pr["rms_fw6"])),
               "orthoglide_rms_before_mm": cs._rms(og["position_before"]),
               "orthoglide_rms_after_mm": cs._rms(og["position_after"]),
               "orthoglide_orientation_before_rad": cs._rms(og["orientation_before"]),
               "orthoglide_orientation_after_rad": cs._rms(og["orientation_after"])}
    with open(os.path.join(out, "calibration.json"), "w", encoding="utf-8") as f:
        json.dump(jsonable(summary), f, indent=1, allow_nan=False)
    title = "pkmsens calibration study"
    sub = "Identification, compensation and firmware comparison on simulated machines (mm, deg)."
    with open(os.path.join(out, "calibration.html"), "w", encoding="utf-8") as f:
        f.write(render_html(title, render_markdown(title, sub + " Also as Markdown: [calibration.md](calibration.md).",
                                                   sections)))
    with open(os.path.join(out, "calibration.md"), "w", encoding="utf-8") as f:
        f.write(render_markdown(title, sub + " Also as HTML: [calibration.html](calibration.html).", sections))
    return summary


def main(args) -> int:
    """``pkmsens calibration-study``: check --out first, run the studies, write the report."""
    try:
        folder = OutputFolder(args.out, command="calibration-study", force=bool(getattr(args, "force", False)))
        summary = build(folder, quick=args.quick, seed=args.seed)
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"error: cannot write the calibration report: {_describe(exc)}", file=sys.stderr)
        return 1
    if folder.moved_aside is not None:
        print(f"the previous {folder.dest} was moved to {folder.moved_aside}")
    print(f"wrote {folder.dest / 'calibration.html'} (and .md, figures, data)")
    print(f"printer: RMS error ratio pkmsens / firmware-9 = {summary['printer_ratio']:.3f}")
    return 0


# ---- pkmsens calibrate --out --------------------------------------------------------------------
FIT_FILES = ("calibration.json", "errors.csv")


def check_fit_output(out, force: bool = False) -> None:
    """Check ``calibrate --out DIR`` before the fit: DIR may receive calibration.json and errors.csv
    (pkmsens._files.check_files: an allowed folder; each file missing, or written by pkmsens and
    unchanged; with force a foreign file would be moved aside). Raises OutputError."""
    check_files(out, FIT_FILES, force=force)


def fit_files(summary: dict, errors, labels) -> dict[str, str]:
    """The two files of ``calibrate --out``: calibration.json (strict JSON: NaN and infinities
    become null) and errors.csv (one row of the 60 raw errors, mm and rad, repr of each float)."""
    errs = np.asarray(errors, dtype=float).reshape(-1)
    if len(errs) != len(labels):
        raise ValueError(f"errors must have {len(labels)} values, got {len(errs)}")
    text_json = json.dumps(jsonable(summary), indent=1, allow_nan=False) + "\n"
    row = ",".join(repr(float(x)) if np.isfinite(x) else "nan" for x in errs)
    text_csv = "# " + ",".join(labels) + "  (mm, rad)\n" + row + "\n"
    return {"calibration.json": text_json, "errors.csv": text_csv}


def write_fit(out, summary: dict, errors, labels, force: bool = False) -> WriteResult:
    """Write calibration.json and errors.csv into the folder out (pkmsens._files.write_files:
    each file atomically; a file pkmsens did not write is refused, or with force moved aside).
    Raises OutputError."""
    return write_files(out, fit_files(summary, errors, labels), command="calibrate", force=force)
