"""PNG plots of an evaluation report, drawn headless and byte-for-byte reproducible.

matplotlib is imported inside the functions (the CLI starts without it) and
used through its object API on the Agg canvas, never through pyplot, so no
display, global figure state or user ``matplotlibrc`` is involved: every
figure is drawn under matplotlib's default style at a fixed size and DPI,
and saved without the ``Software`` metadata (the version string), so a
re-run gives identical bytes within one pinned environment.
"""

from __future__ import annotations

import io

import numpy as np

#: The plots of a report, in the order :func:`report_figures` draws them.
PLOTS = ("residuals", "convergence", "scene")
#: Resolution of every plot, dots per inch.
DPI = 100
#: Size of every plot, inches.
FIGSIZE = (9.0, 6.0)
#: Length of the drawn frame axes in the 3D view, as a fraction of the scene size.
_AXIS_FRACTION = 0.08


def _new_figure(figsize: tuple[float, float] = FIGSIZE):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def _styled(draw):
    """Run ``draw()`` under matplotlib's default style only and return its PNG bytes."""
    import matplotlib.style

    with matplotlib.style.context("default"):
        return _png(draw())


def residuals_png(report: dict) -> bytes:
    """Loop residual (and held-out residual, reprojection RMS) per pose, poses standing out in red.

    Parameters
    ----------
    report : dict
        A report document (``per_pose`` and ``cross_validation`` are read).

    Returns
    -------
    bytes
        The PNG.
    """
    poses = report["per_pose"]
    flagged = {f["index"] for f in (report.get("cross_validation") or {}).get("flagged", [])}
    with_reproj = any("reproj_rms_px" in p for p in poses)

    def draw():
        fig = _new_figure()
        panels = [("rot_deg", "held_out_rot_deg", "loop rotation (deg)")]
        panels.append(("trans_mm", "held_out_trans_mm", "loop translation (mm)"))
        if with_reproj:
            panels.append(("reproj_rms_px", None, "reprojection RMS (px)"))
        axes = fig.subplots(len(panels), 1, sharex=True)
        x = np.arange(len(poses))
        colours = ["tab:red" if p["index"] in flagged else "tab:blue" for p in poses]
        for ax, (key, held_key, label) in zip(axes, panels, strict=True):
            ax.bar(x, [p.get(key, 0.0) for p in poses], color=colours, width=0.6, label="in-sample")
            if held_key and any(held_key in p for p in poses):
                held = [p.get(held_key, np.nan) for p in poses]
                ax.plot(x, held, "D", color="tab:orange", markersize=5, label="held out (cross-validation)")
                ax.legend(loc="upper right", fontsize="small")
            ax.set_ylabel(label)
            ax.grid(axis="y", alpha=0.3)
        axes[-1].set_xticks(x, [str(p["index"]) for p in poses])
        axes[-1].set_xlabel("pose index" + ("  (red: stands out in cross-validation)" if flagged else ""))
        m = report["metrics"]
        fig.suptitle(f"Residuals per pose: {report['calibration']} ({m['solver']}, {m['configuration']})")
        fig.tight_layout()
        return fig

    return _styled(draw)


def convergence_png(report: dict) -> bytes:
    """Error against the number of poses solved on (``convergence`` of the report).

    With a known answer the error of X against it is drawn; the loop residual
    over all poses always.

    Returns
    -------
    bytes
        The PNG.
    """
    from matplotlib.ticker import FuncFormatter

    conv = report["convergence"]
    rows = [r for r in conv["rows"] if "refused" not in r]
    x_key = next(iter(k for r in rows for k in r.get("error_vs_truth", {})), None)
    n = [r["n_poses"] for r in rows]
    curves = {"rot": [("o-", "loop residual RMS, all poses", [r["loop_rot_rms_deg"] for r in rows])]}
    curves["trans"] = [("o-", "loop residual RMS, all poses", [r["loop_trans_rms_mm"] for r in rows])]
    if x_key is not None:
        truth = [r["error_vs_truth"].get(x_key) for r in rows]
        curves["rot"].append(("s-", f"{x_key} error vs truth", [t["rot_deg"] for t in truth]))
        curves["trans"].append(("s-", f"{x_key} error vs truth", [t["trans_mm"] for t in truth]))
    refused = [r for r in conv["rows"] if "refused" in r]

    def draw():
        fig = _new_figure()
        ax_rot, ax_trans = fig.subplots(2, 1, sharex=True)
        plain = FuncFormatter(lambda v, _: f"{v:g}")  # 0.3, not 3 x 10^-1
        for ax, key, label in ((ax_rot, "rot", "rotation (deg)"), (ax_trans, "trans", "translation (mm)")):
            values = [v for _, _, ys in curves[key] for v in ys]
            for style, name, ys in curves[key]:
                ax.plot(n, ys, style, label=name)
            ax.set_ylabel(label)
            # log scale only for positive values: noise-free data give zeros, and a degenerate set nothing
            if values and min(values) > 0:
                ax.set_yscale("log")
                ax.yaxis.set_minor_formatter(plain)
            ax.yaxis.set_major_formatter(plain)
            ax.grid(alpha=0.3, which="both")
            if values:
                ax.legend(loc="upper right", fontsize="small")
        if not rows:
            reason = refused[0]["refused"] if refused else "no subset of at least 3 poses"
            message = "no subset of the poses could be solved:\n" + _wrap(reason)
            ax_rot.text(
                0.5, 0.5, message, ha="center", va="center", transform=ax_rot.transAxes, fontsize="small"
            )
            sizes = [r["n_poses"] for r in refused] or [0]
            ax_trans.set_xlim(min(sizes) - 1, max(sizes) + 1)
        note = f"  (refused at n = {', '.join(str(r['n_poses']) for r in refused)})" if refused else ""
        ax_trans.set_xlabel("number of poses solved on" + note)
        fig.suptitle(f"Error against number of poses ({conv['resolved_with']['solver']})")
        fig.tight_layout()
        return fig

    return _styled(draw)


def _wrap(text: str, width: int = 90) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


def _frame_axes(ax, T: np.ndarray, length: float, width: float = 1.0) -> None:
    for k, colour in enumerate(("tab:red", "tab:green", "tab:blue")):
        end = T[:3, 3] + length * T[:3, k]
        ax.plot(*np.stack([T[:3, 3], end]).T, color=colour, linewidth=width)


def scene_png(report: dict, scene) -> bytes:
    """3D view in the base frame: robot flange poses, board and camera.

    Parameters
    ----------
    report : dict
        A report document (for the title).
    scene : handeye_cli.stages.evaluate.Scene
        ``base_T_flange`` (N, 4, 4), ``base_T_cam`` and ``base_T_target``
        ((1, 4, 4) for the fixed one, (N, 4, 4) for the moving one) and
        ``board_outline_m`` (4, 3), metres.

    Returns
    -------
    bytes
        The PNG.
    """
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3d projection)

    P = np.asarray(scene.base_T_flange, dtype=float)
    cams = np.asarray(scene.base_T_cam, dtype=float)
    targets = np.asarray(scene.base_T_target, dtype=float)
    outline = np.asarray(scene.board_outline_m, dtype=float)
    boards = np.einsum("nij,kj->nki", targets[:, :3, :3], outline) + targets[:, None, :3, 3]
    pts = np.concatenate([P[:, :3, 3], cams[:, :3, 3], boards.reshape(-1, 3), np.zeros((1, 3))])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = float(max(np.max(hi - lo), 1e-3))
    length = _AXIS_FRACTION * size

    def draw():
        fig = _new_figure((8.0, 7.0))
        ax = fig.add_subplot(projection="3d")
        ax.plot(*P[:, :3, 3].T, "o", color="0.3", markersize=3, label="flange (reported)")
        for T in P:
            _frame_axes(ax, T, 0.5 * length, 0.8)
        for k, corners in enumerate(boards):
            ring = np.vstack([corners, corners[:1]])
            ax.plot(*ring.T, color="tab:purple", linewidth=1.2, label="board" if k == 0 else None)
        for k, T in enumerate(cams):
            _frame_axes(ax, T, length, 1.5)
            ax.plot(*T[:3, 3], "^", color="black", markersize=6, label="camera" if k == 0 else None)
        _frame_axes(ax, np.eye(4), 1.5 * length, 2.0)
        ax.text(0.0, 0.0, 0.0, " base", fontsize="small")
        centre = (lo + hi) / 2
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - size / 2, c + size / 2)
        ax.set_box_aspect((1.0, 1.0, 1.0))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.legend(loc="upper left", fontsize="small")
        m = report["metrics"]
        ax.set_title(f"Robot poses, board and camera in the base frame ({m['configuration']})")
        return fig

    return _styled(draw)


def report_figures(report: dict, scene) -> dict[str, bytes]:
    """Every plot of a report: name (:data:`PLOTS`) -> PNG bytes.

    Parameters
    ----------
    report : dict
        The report document of :func:`handeye_cli.stages.evaluate.run`.
    scene : handeye_cli.stages.evaluate.Scene
        The 3D view's poses.

    Returns
    -------
    dict of str to bytes
        In the order of :data:`PLOTS`; ``convergence`` only when the report has that curve.
    """
    figures = {"residuals": residuals_png(report)}
    if "convergence" in report:
        figures["convergence"] = convergence_png(report)
    figures["scene"] = scene_png(report, scene)
    return figures
