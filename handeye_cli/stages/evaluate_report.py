"""Text of an evaluation for people: the stderr summary, the solver-comparison table and the Markdown report.

Rendering only: every figure comes from the report document of
:func:`handeye_cli.stages.evaluate.run`. Wall times appear in the stderr
table only; the Markdown report holds none, so a re-run writes the same bytes.
"""

from __future__ import annotations

from handeye_cli.convert import UNKNOWNS
from handeye_cli.model import Configuration


def _fmt(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _truth_cells(row: dict, keys: tuple[str, str]) -> list[str]:
    e = row.get("error_vs_truth", {})
    cells = []
    for k in keys:
        cells += [_fmt(e[k]["rot_deg"], 3), _fmt(e[k]["trans_mm"], 2)] if k in e else ["-", "-"]
    return cells


def comparison_rows(
    report: dict, timings_s: tuple[float | None, ...] | None = None
) -> tuple[list[str], list[list[str]]]:
    """Header and cells of the solver comparison (the paper's table).

    Parameters
    ----------
    report : dict
        From :func:`handeye_cli.stages.evaluate.run`.
    timings_s : tuple, optional
        Wall time of each row (:attr:`handeye_cli.stages.evaluate.Evaluation.timings_s`):
        adds a ``time ms`` column. None: no time column (the Markdown report).

    Returns
    -------
    header : list of str
    rows : list of list of str
        One per comparison row; a refused row carries its message in the last cell.
    """
    cfg = Configuration(report["metrics"]["configuration"])
    x_key, y_key = UNKNOWNS[cfg]
    truth = any("error_vs_truth" in r for r in report.get("comparison", []))
    header = ["solver", "refine", "vert. corr."]
    if truth:
        header += [f"{x_key} deg", f"{x_key} mm", f"{y_key} deg", f"{y_key} mm"]
    header += ["loop deg", "loop mm", "reproj px", "repeat mm", "ortho"]
    header += ["time ms", "status"] if timings_s is not None else ["status"]
    comparison = report.get("comparison", [])
    times = timings_s if timings_s is not None else [None] * len(comparison)
    out = []
    for row, t in zip(comparison, times, strict=True):
        vc = row.get("vertical_correction")
        cells = [row["solver"], "-" if row["status"] != "ok" else ("yes" if row["refine"] else "no")]
        cells.append("n/a" if vc is None else ("yes" if vc else "no"))
        if row["status"] != "ok":
            cells += ["-"] * (len(header) - len(cells) - 1) + [f"refused: {row['message']}"]
            out.append(cells)
            continue
        if truth:
            cells += _truth_cells(row, (x_key, y_key))
        cells += [
            _fmt(row["loop_rot_rms_deg"], 3),
            _fmt(row["loop_trans_rms_mm"], 2),
            _fmt(row.get("reproj_rms_px"), 3),
            _fmt(row["repeat_positioning_mm"], 2),
            _fmt(row.get("raw_orthogonality"), 4),
            *([_fmt(None if t is None else 1e3 * t, 1)] if timings_s is not None else []),
            "ok",
        ]
        out.append(cells)
    return header, out


def comparison_table(report: dict, timings_s: tuple[float | None, ...]) -> str:
    """The solver comparison as a fixed-width text table for stderr, with each row's wall time."""
    header, rows = comparison_rows(report, timings_s)
    # the last column (status, or a refusal's message) is not padded
    width = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header) - 1)] + [0]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(r, width, strict=True)).rstrip() for r in [header, *rows]
    )


def summary(report: dict) -> str:
    """A few lines for stderr: the headline figures and the poses that stand out."""
    m = report["metrics"]
    lines = [
        f"{m['configuration']}, {m['dof']}-DOF, solver {m['solver']}, {m['n_poses']} poses",
        f"loop residual RMS: {m['loop_rot_rms_deg']:.3f} deg, {m['loop_trans_rms_mm']:.2f} mm "
        f"(max {m['loop_rot_max_deg']:.3f} deg, {m['loop_trans_max_mm']:.2f} mm)",
    ]
    if "reproj_rms_px" in m:
        lines.append(
            f"reprojection RMS through the chain: {m['reproj_rms_px']:.3f} px ({m['n_corners']} corners)"
        )
    rp = m["repeat_positioning"]
    lines.append(
        f"repeat positioning error ({rp['point']}): {rp['rms_mm']:.2f} mm RMS, {rp['max_mm']:.2f} mm max"
    )
    if "raw_orthogonality" in m:
        lines.append(f"raw rotation orthogonality |R^T R - I|: {m['raw_orthogonality']:.3g}")
    truth = m.get("error_vs_truth")
    for key, e in (truth or {}).items():
        if key != "source":
            lines.append(f"error vs {truth['source']}: {key} {e['rot_deg']:.3f} deg, {e['trans_mm']:.2f} mm")
    if report.get("crlb"):
        from handeye_cli.stages.evaluate_crlb import crlb_lines

        lines += crlb_lines(report["crlb"])
    cv = report.get("cross_validation")
    unsolved = [("cross-validation", "fold", cv.get("folds", []) if cv else [])]
    unsolved.append(("poses curve", "subset", (report.get("convergence") or {}).get("rows", [])))
    for what, unit, rows in unsolved:
        if rows and all("refused" in r for r in rows):
            lines.append(f"{what}: no {unit} of the poses could be solved: {rows[0]['refused']}")
    if cv and "held_out_rot_rms_deg" in cv:
        lines.append(
            f"{cv['method']} held-out loop residual RMS: {cv['held_out_rot_rms_deg']:.3f} deg, "
            f"{cv['held_out_trans_rms_mm']:.2f} mm"
        )
        for f in cv["flagged"]:
            lines.append(
                f"  pose {f['index']} stands out: {f['held_out_rot_deg']:.3f} deg, "
                f"{f['held_out_trans_mm']:.2f} mm held out (robust z {f['held_out_z']:.1f})"
            )
    return "\n".join(lines)


def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
        *("| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows),
    ]


def markdown(report: dict, plot_links: dict[str, str]) -> str:
    """The report for people: headline figures, per-pose table, cross-validation, comparison, plots.

    A function of the report alone (no wall times), so a re-run gives the same bytes.

    Parameters
    ----------
    report : dict
        From :func:`handeye_cli.stages.evaluate.run`.
    plot_links : dict
        Plot title -> path relative to the Markdown file.
    """
    m = report["metrics"]
    lines = [
        f"# Hand-eye calibration report: {report['calibration']}",
        "",
        f"Pose set `{report['poses']}`; {m['configuration']}, {m['dof']}-DOF robot, "
        f"solver `{m['solver']}`, {m['n_poses']} poses.",
        "",
        "## Summary",
        "",
        *(f"- {line}" for line in summary(report).splitlines()[1:] if not line.startswith("  ")),
        "",
    ]
    truth = m.get("error_vs_truth")
    if truth:
        keys = [k for k in truth if k != "source"]
        fields = list(truth[keys[0]])
        lines += [f"## Error vs {truth['source']}", ""]
        lines += _md_table(
            ["transform", *fields], [[k, *(f"{truth[k][f]:.4f}" for f in fields)] for k in keys]
        )
        lines.append("")
    held = any("held_out_z" in p for p in report["per_pose"])
    header = ["pose", "loop deg", "loop mm", "reproj px", "repeat mm"]
    header += ["held-out deg", "held-out mm", "robust z"] if held else []
    rows = []
    for p in report["per_pose"]:
        r = [str(p["index"]), _fmt(p["rot_deg"], 3), _fmt(p["trans_mm"], 2), _fmt(p.get("reproj_rms_px"), 3)]
        r.append(_fmt(p["repeat_mm"], 2))
        if held:
            r += [_fmt(p.get("held_out_rot_deg"), 3), _fmt(p.get("held_out_trans_mm"), 2)]
            r.append(_fmt(p.get("held_out_z"), 1))
        rows.append(r)
    lines += ["## Per pose", "", *_md_table(header, rows), ""]
    cv = report.get("cross_validation")
    if cv:
        lines += [f"## Cross-validation ({cv['method']})", ""]
        if "fold_deviation" in cv:
            d = cv["fold_deviation"]
            how = (
                "re-solved" if cv.get("refit", {}).get("method") != "linearised" else "refitted (linearised)"
            )
            lines.append(
                f"Each fold {how} with `{cv['resolved_with']['solver']}`"
                f"{' + refinement' if cv['resolved_with']['refine'] else ''}; its {d['transform']} lies "
                f"{d['rot_rms_deg']:.3f} deg / {d['trans_rms_mm']:.2f} mm (RMS) from the calibration's."
            )
            if "refit" in cv:
                lines.append(f"Refits: {cv['refit']['method']}, {cv['refit']['reason']}.")
            named = ", ".join(str(f["index"]) for f in cv["flagged"]) or "none"
            lines.append(f"Poses whose held-out error stands out (robust z > {cv['outlier_z']:g}): {named}.")
        for r in cv["folds"]:
            if "refused" in r:
                lines.append(f"- fold {r['fold']} (held out {r['held_out']}) refused: {r['refused']}")
        lines.append("")
    if report.get("comparison"):
        header, rows = comparison_rows(report)
        lines += ["## Solver comparison", "", *_md_table(header, rows), ""]
    if plot_links:
        lines += ["## Plots", ""]
        for title, link in plot_links.items():
            lines += [f"![{title}]({link})", ""]
    return "\n".join(lines)
