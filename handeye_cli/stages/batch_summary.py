"""The summary of `handeye batch`: one row per session, the calibration's jumps, the drift plot."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable

import numpy as np

SUMMARY_COLUMNS = (
    "session",
    "status",
    "message",
    "date",
    "configuration",
    "dof",
    "solver",
    "transform",
    "tx_mm",
    "ty_mm",
    "tz_mm",
    "rx_deg",
    "ry_deg",
    "rz_deg",
    "sigma_tx_mm",
    "sigma_ty_mm",
    "sigma_tz_mm",
    "sigma_rx_deg",
    "sigma_ry_deg",
    "sigma_rz_deg",
    "loop_rot_rms_deg",
    "loop_trans_rms_mm",
    "n_poses",
    "observability",
)


def order_for_drift(rows: list[dict]) -> list[dict]:
    """Calibrated sessions in date order (undated ones after, by name)."""
    ok = [r for r in rows if r.get("status") == "ok" and "X" in r]
    return sorted(ok, key=lambda r: (r.get("date") or "9999", r["session"]))


def drift(rows: list[dict], k: float) -> list[dict]:
    """The jumps of the calibration between consecutive sessions, as summary entries."""
    from handeye_cli.core.drift import find_jumps

    ordered = order_for_drift(rows)
    by_transform: dict[str, list[dict]] = {}
    for row in ordered:  # eye-in-hand and eye-to-hand sessions are not compared with each other
        by_transform.setdefault(row["transform"], []).append(row)
    entries = []
    for transform, group in sorted(by_transform.items()):
        X = np.array([r["X"] for r in group])
        sig = lambda keys, g=group: np.array([[r.get(k, np.nan) for k in keys] for r in g], float)  # noqa: E731
        rot = sig(("sigma_rx_deg", "sigma_ry_deg", "sigma_rz_deg"))
        trans = sig(("sigma_tx_mm", "sigma_ty_mm", "sigma_tz_mm"))
        for jump in find_jumps(X, rot, trans, k=k):
            unit = "deg" if jump.what == "rotation" else "mm"
            entries.append(
                {
                    "transform": transform,
                    "before": group[jump.before]["session"],
                    "after": group[jump.after]["session"],
                    "what": jump.what,
                    f"step_{unit}": round(jump.step, 4),
                    f"allowed_{unit}": round(jump.allowed, 4),
                }
            )
    return entries


def summary_rows(rows: Iterable[dict]) -> list[dict]:
    """Rows in session order, with the summary's columns only, numbers rounded for people."""
    out = []
    for row in sorted(rows, key=lambda r: r["session"]):
        entry = {}
        for column in SUMMARY_COLUMNS:
            value = row.get(column, "")
            if isinstance(value, float):
                value = round(value, 6)
            entry[column] = value
        out.append(entry)
    return out


def summary_csv(rows: list[dict]) -> bytes:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue().encode("utf-8")


def summary_doc(rows: list[dict], jumps: list[dict], provenance: dict) -> dict:
    counts: dict[str, int] = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    return {
        "schema": "handeye/batch_summary/1",
        "sessions": len(rows),
        "status_counts": dict(sorted(counts.items())),
        "rows": rows,
        "jumps": jumps,
        "provenance": provenance,
    }


#: The last drift plots drawn in this process, by what they show: a re-run (or the same archive batched
#: again in one process, as the tests do) gets the same bytes without drawing them again (0.3 to 1 CPU s).
_DRIFT_PNGS: dict[str, bytes] = {}


def drift_png(rows: list[dict]) -> bytes:
    """Translation and rotation vector of each calibrated session against its date or index."""
    import json

    ordered = order_for_drift(rows)
    shown = ("session", "date", "transform", *_DRIFT_COLUMNS)
    key = json.dumps([[r.get(c) for c in shown] for r in ordered], default=str)
    if key not in _DRIFT_PNGS:
        if len(_DRIFT_PNGS) >= 4:
            _DRIFT_PNGS.clear()
        _DRIFT_PNGS[key] = _draw_drift(ordered)
    return _DRIFT_PNGS[key]


_DRIFT_COLUMNS = tuple(
    f"{prefix}{kind}{axis}_{unit}"
    for kind, unit in (("t", "mm"), ("r", "deg"))
    for prefix in ("", "sigma_")
    for axis in "xyz"
)


def _draw_drift(ordered: list[dict]) -> bytes:
    from handeye_cli.io.plots import _new_figure, _styled

    def draw():
        fig = _new_figure((10.0, 6.5))
        ax_t, ax_r = fig.subplots(2, 1, sharex=True)
        dated = bool(ordered) and all(r.get("date") for r in ordered)
        x = np.arange(len(ordered))
        for axis, (ax, cols, sig, unit) in enumerate(
            [
                (ax_t, ("tx_mm", "ty_mm", "tz_mm"), ("sigma_tx_mm", "sigma_ty_mm", "sigma_tz_mm"), "mm"),
                (
                    ax_r,
                    ("rx_deg", "ry_deg", "rz_deg"),
                    ("sigma_rx_deg", "sigma_ry_deg", "sigma_rz_deg"),
                    "deg",
                ),
            ]
        ):
            for c, s, label in zip(cols, sig, "xyz", strict=True):
                y = np.array([r.get(c, np.nan) for r in ordered], float)
                e = np.array([r.get(s, np.nan) for r in ordered], float)
                # each component about its own median, so mm-sized drift shows beside metre offsets
                ref = float(np.nanmedian(y)) if len(y) else 0.0
                ax.errorbar(
                    x,
                    y - ref,
                    yerr=np.nan_to_num(e),
                    fmt="o-",
                    ms=3,
                    capsize=2,
                    label=f"{label} (median {ref:.3f} {unit})",
                )
            ax.set_ylabel(f"{'translation' if axis == 0 else 'rotation vector'} - median ({unit})")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="best")
        ax_r.set_xticks(x)
        ax_r.set_xticklabels(
            [r["date"] if dated else r["session"] for r in ordered], rotation=60, fontsize=7, ha="right"
        )
        ax_r.set_xlabel("session date" if dated else "session")
        name = ordered[0]["transform"] if ordered else "X"
        fig.suptitle(f"{name} per session, 1-sigma bars ({len(ordered)} calibrated sessions)")
        fig.tight_layout()
        return fig

    return _styled(draw)
