"""The one plot `handeye evaluate` draws by default: residuals per pose and the poses curve, drawn cheaply.

matplotlib costs about 0.15 s of CPU per panel on the development machine,
more than a whole pose-pair `solve` (0.1 to 0.2 s); this figure is drawn with
OpenCV's raster primitives instead (a few milliseconds) and PNG-encoded by
OpenCV, byte-for-byte reproducible. The detailed figures (``--all-plots``)
stay with matplotlib (:mod:`handeye_cli.io.plots`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Name of the plot in the report's ``plots`` list (``<prefix>_summary.png``).
SUMMARY_PLOT = "summary"
#: Pose labels on the x axis: at most this many.
MAX_POSE_LABELS = 12
_W, _PANEL_H, _TOP = 1100, 190, 40
_LEFT = (70, 720)  # x range of the per-pose panels, px
_RIGHT = (800, 1080)  # x range of the curve panels, px
_BLUE, _RED, _ORANGE, _GREY, _BLACK = (
    (180, 119, 31),
    (40, 39, 214),
    (14, 127, 255),
    (200, 200, 200),
    (0, 0, 0),
)


def _text(img, s: str, org: tuple[int, int], scale: float = 0.4, colour=_BLACK, right: bool = False) -> None:
    import cv2

    if right:
        (w, _), _ = cv2.getTextSize(s, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
        org = (org[0] - w, org[1])
    cv2.putText(img, s, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def _axes(img, x_range, y0: int, y1: int, top: float, label: str) -> Callable[[float], int]:
    """A frame with 4 y ticks from 0 to ``top``; returns value -> y pixel."""
    import cv2

    x0, x1 = x_range
    cv2.rectangle(img, (x0, y0), (x1, y1), _BLACK, 1)
    for k in range(5):
        v = top * k / 4
        y = int(round(y1 - (y1 - y0) * k / 4))
        cv2.line(img, (x0 - 4, y), (x0, y), _BLACK, 1)
        if 0 < k < 4:
            cv2.line(img, (x0 + 1, y), (x1 - 1, y), _GREY, 1)
        _text(img, f"{v:.3g}", (x0 - 6, y + 4), 0.35, right=True)
    _text(img, label, (x0 + 6, y0 + 14), 0.42)
    return lambda v: int(round(y1 - (y1 - y0) * min(max(float(v), 0.0), top) / top))


def _diamond(img, x: int, y: int, r: int, colour) -> None:
    import cv2

    cv2.fillConvexPoly(
        img, np.array([[x, y - r], [x + r, y], [x, y + r], [x - r, y]], np.int32), colour, cv2.LINE_AA
    )


def _per_pose_panel(img, poses, key, held_key, label, y0, y1, flagged) -> None:
    import cv2

    values = [float(p.get(key) or 0.0) for p in poses]
    held = [p.get(held_key) for p in poses] if held_key else []
    top = max([*values, *(h for h in held if h is not None), 1e-12]) * 1.1
    to_y = _axes(img, _LEFT, y0, y1, top, label)
    n = len(poses)
    pitch = (_LEFT[1] - _LEFT[0]) / max(n, 1)
    half = max(int(0.3 * pitch), 1)
    step = max(1, int(np.ceil(n / MAX_POSE_LABELS)))
    for i, p in enumerate(poses):
        x = int(round(_LEFT[0] + (i + 0.5) * pitch))
        colour = _RED if p["index"] in flagged else _BLUE
        cv2.rectangle(img, (x - half, to_y(values[i])), (x + half, y1 - 1), colour, -1)
        if held and held[i] is not None:
            _diamond(img, x, to_y(held[i]), 4, _ORANGE)
        if i % step == 0:
            _text(img, str(p["index"]), (x - 6, y1 + 13), 0.33)


def _curve_panel(img, rows, key, truth_field, x_key, label, y0, y1) -> None:
    import cv2

    n = np.array([r["n_poses"] for r in rows], dtype=float)
    curves = [([r[key] for r in rows], _BLUE)]
    if x_key is not None:
        curves.append(([r["error_vs_truth"][x_key][truth_field] for r in rows], _ORANGE))
    top = max(max(v) for v, _ in curves) * 1.1 or 1e-12
    to_y = _axes(img, _RIGHT, y0, y1, top, label)
    lo, hi = n.min(), max(n.max(), n.min() + 1)

    def to_x(v):
        return int(round(_RIGHT[0] + 8 + (_RIGHT[1] - _RIGHT[0] - 16) * (v - lo) / (hi - lo)))

    for values, colour in curves:
        pts = np.array([[to_x(a), to_y(b)] for a, b in zip(n, values, strict=True)], np.int32)
        cv2.polylines(img, [pts], False, colour, 1, cv2.LINE_AA)
        for x, y in pts:
            cv2.circle(img, (int(x), int(y)), 3, colour, -1, cv2.LINE_AA)
    _text(img, f"{int(lo)}", (to_x(lo) - 4, y1 + 13), 0.33)
    _text(img, f"{int(n.max())} poses", (to_x(n.max()), y1 + 13), 0.33, right=True)


def summary_png(report: dict) -> bytes:
    """Residuals per pose (bars in-sample, orange diamonds held out, red where a pose stands out) and,
    beside them, the loop residual (blue) and the error against a known answer (orange) against the
    number of poses solved on.

    Returns
    -------
    bytes
        The PNG.
    """
    import cv2

    poses = report["per_pose"]
    flagged = {f["index"] for f in (report.get("cross_validation") or {}).get("flagged", [])}
    panels = [("rot_deg", "held_out_rot_deg", "loop rotation (deg)")]
    panels.append(("trans_mm", "held_out_trans_mm", "loop translation (mm)"))
    if any("reproj_rms_px" in p for p in poses):
        panels.append(("reproj_rms_px", "held_out_reproj_rms_px", "reprojection RMS (px)"))
    conv = report.get("convergence") or {}
    rows = [r for r in conv.get("rows", []) if "refused" not in r]
    h = _TOP + _PANEL_H * len(panels) + 30
    img = np.full((h, _W, 3), 255, np.uint8)
    m = report["metrics"]
    _text(
        img,
        f"{report['calibration']}: {m['solver']}, {m['configuration']}, {m['n_poses']} poses",
        (70, 24),
        0.55,
    )
    for k, (key, held_key, label) in enumerate(panels):
        y0 = _TOP + _PANEL_H * k
        _per_pose_panel(img, poses, key, held_key, label, y0, y0 + _PANEL_H - 30, flagged)
    legend = "pose: bars in-sample, diamonds held out, red stands out"
    _text(img, legend, (_LEFT[0], h - 6), 0.38)
    x_key = next(iter(rows[-1].get("error_vs_truth", {})), None) if rows else None
    for k, (key, field, unit) in enumerate(
        (("loop_rot_rms_deg", "rot_deg", "deg"), ("loop_trans_rms_mm", "trans_mm", "mm"))
    ):
        if not rows:
            break
        y0 = _TOP + _PANEL_H * k
        label = f"vs poses solved on ({unit})" + (f"; {x_key} vs truth" if x_key else "")
        _curve_panel(img, rows, key, field, x_key, label, y0, y0 + _PANEL_H - 30)
    if conv and not rows:
        refused = [r["refused"] for r in conv.get("rows", []) if "refused" in r]
        _text(img, "poses curve: no subset could be solved", (_RIGHT[0], _TOP + 20), 0.4)
        if refused:
            _text(img, refused[0][:60], (_RIGHT[0], _TOP + 40), 0.33)
    ok, png = cv2.imencode(".png", img)
    if not ok:
        raise RuntimeError("OpenCV could not encode the summary plot")
    return png.tobytes()
