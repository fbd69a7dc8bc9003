"""Where the robot of `handeye grasp` can go: a cylinder, a box and a yaw range, from options or a file.

A workspace comes from a YAML mapping (``WORKSPACE_KEYS``), from an artefact's
``robot.workspace`` (a pose set, detections or recording of the parallel
robot), or from the command line (``--workspace-cylinder-mm``,
``--workspace-box-mm``, ``--yaw-range-deg``), the options on top of the file.
Lengths are metres inside; the regions' tests are :mod:`handeye_cli.core.grasp`'s.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from handeye_cli.core import grasp as core
from handeye_cli.errors import InputError

#: Keys of a workspace mapping (a workspace YAML, or ``robot.workspace`` of a pose set).
WORKSPACE_KEYS = (
    "cylinder_center_m",
    "cylinder_radius_m",
    "cylinder_height_m",
    "box_min_m",
    "box_max_m",
    "yaw_range_deg",
)
_WORKSPACE_GROUPS = {
    "cylinder": ("cylinder_center_m", "cylinder_radius_m", "cylinder_height_m"),
    "box": ("box_min_m", "box_max_m"),
}


@dataclass(frozen=True, kw_only=True, eq=False)
class Workspace:
    """Where the robot can go, with who said so (an option or a file), for the artefact."""

    cylinder: core.Cylinder | None = None
    box: core.Box | None = None
    yaw_range_deg: tuple[float, float] | None = None  # flange yaw [lo, hi], deg (4-DOF)
    given_by: dict[str, str] = field(default_factory=dict)  # "cylinder" | "box" | "yaw_range_deg" -> source

    def merged(self, other: Workspace) -> Workspace:
        """This workspace with ``other``'s entries on top of it."""
        return Workspace(
            cylinder=other.cylinder or self.cylinder,
            box=other.box or self.box,
            yaw_range_deg=other.yaw_range_deg or self.yaw_range_deg,
            given_by={**self.given_by, **other.given_by},
        )


def _numbers(text: str, count: int, option: str, names: str) -> list[float]:
    """Parse ``"a,b,c"`` into ``count`` finite floats.

    Raises
    ------
    InputError
        Naming ``option`` and the expected ``names`` when the text does not hold them.
    """
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        raise InputError(f"{option}: expected {count} comma-separated numbers {names}, got {text!r}")
    return values


def _cylinder_from_mm(values: list[float]) -> core.Cylinder:
    """``X,Y,Z_MIN,Z_MAX,R`` in mm (``--workspace-cylinder-mm``) as a cylinder in metres.

    Raises
    ------
    InputError
        If ``Z_MIN > Z_MAX`` or ``R <= 0``.
    """
    x, y, z_min, z_max, r = (v / 1e3 for v in values)
    if z_min > z_max or r <= 0:
        raise InputError(f"--workspace-cylinder-mm: need Z_MIN <= Z_MAX and R > 0, got {values}")
    return core.Cylinder(centre_xy_m=np.array([x, y]), z_min_m=z_min, z_max_m=z_max, radius_m=r)


def _box_from_mm(values: list[float]) -> core.Box:
    """``X_MIN,X_MAX,Y_MIN,Y_MAX,Z_MIN,Z_MAX`` in mm (``--workspace-box-mm``) as a box in metres.

    Raises
    ------
    InputError
        If a minimum exceeds its maximum.
    """
    lo, hi = np.array(values[0::2]) / 1e3, np.array(values[1::2]) / 1e3
    if np.any(lo > hi):
        raise InputError(f"--workspace-box-mm: need each minimum <= its maximum, got {values}")
    return core.Box(min_m=lo, max_m=hi)


def _yaw_range(values: list[float], option: str) -> tuple[float, float]:
    """``[lo, hi]`` in degrees, checked.

    Raises
    ------
    InputError
        If ``lo > hi``.
    """
    lo, hi = values
    if lo > hi:
        raise InputError(f"{option}: need LO <= HI, got [{lo:g}, {hi:g}]")
    return (float(lo), float(hi))


def workspace_from_options(
    base: Workspace,
    *,
    cylinder_mm: str | None = None,
    box_mm: str | None = None,
    yaw_range_deg: str | None = None,
) -> Workspace:
    """``base`` (from a file, or empty) with the command line's workspace options on top.

    Parameters
    ----------
    base : Workspace
        From :func:`workspace_from_doc`, or ``Workspace()``.
    cylinder_mm : str, optional
        ``--workspace-cylinder-mm X,Y,Z_MIN,Z_MAX,R``: vertical cylinder in base, mm.
    box_mm : str, optional
        ``--workspace-box-mm X_MIN,X_MAX,Y_MIN,Y_MAX,Z_MIN,Z_MAX``: box in base, mm.
    yaw_range_deg : str, optional
        ``--yaw-range-deg LO,HI``: flange yaw range, degrees.

    Raises
    ------
    InputError
        Naming the option whose value is malformed.
    """
    ws = base
    if cylinder_mm is not None:
        values = _numbers(cylinder_mm, 5, "--workspace-cylinder-mm", "X,Y,Z_MIN,Z_MAX,R")
        ws = ws.merged(
            Workspace(cylinder=_cylinder_from_mm(values), given_by={"cylinder": "--workspace-cylinder-mm"})
        )
    if box_mm is not None:
        values = _numbers(box_mm, 6, "--workspace-box-mm", "X_MIN,X_MAX,Y_MIN,Y_MAX,Z_MIN,Z_MAX")
        ws = ws.merged(Workspace(box=_box_from_mm(values), given_by={"box": "--workspace-box-mm"}))
    if yaw_range_deg is not None:
        yr = _yaw_range(_numbers(yaw_range_deg, 2, "--yaw-range-deg", "LO,HI"), "--yaw-range-deg")
        ws = ws.merged(Workspace(yaw_range_deg=yr, given_by={"yaw_range_deg": "--yaw-range-deg"}))
    return ws


def workspace_from_doc(doc: dict, source: str) -> Workspace:
    """The workspace of a YAML mapping (``WORKSPACE_KEYS``) or of an artefact's ``robot.workspace``.

    Parameters
    ----------
    doc : dict
        A workspace mapping, or a validated artefact (pose set, detections,
        recording) whose ``robot.workspace`` holds one.
    source : str
        File name for the messages.

    Raises
    ------
    InputError
        On an artefact without ``robot.workspace``, an unknown key, a missing
        partner key, or a value of the wrong shape.
    """
    doc, where, name = _workspace_mapping(doc, source)
    _check_keys(doc, where)
    ws = Workspace()
    if "cylinder_center_m" in doc:
        c = _vector(doc, "cylinder_center_m", 3, where)
        r, h = _positive(doc, "cylinder_radius_m", where), _positive(doc, "cylinder_height_m", where)
        cylinder = core.Cylinder(centre_xy_m=c[:2], z_min_m=c[2] - h / 2, z_max_m=c[2] + h / 2, radius_m=r)
        ws = ws.merged(Workspace(cylinder=cylinder, given_by={"cylinder": name}))
    if "box_min_m" in doc:
        lo, hi = _vector(doc, "box_min_m", 3, where), _vector(doc, "box_max_m", 3, where)
        if np.any(lo > hi):
            raise InputError(
                f"{where}: box_min_m must not exceed box_max_m, got {lo.tolist()} > {hi.tolist()}"
            )
        ws = ws.merged(Workspace(box=core.Box(min_m=lo, max_m=hi), given_by={"box": name}))
    if "yaw_range_deg" in doc:
        yr = _yaw_range(list(_vector(doc, "yaw_range_deg", 2, where)), f"{where}: yaw_range_deg")
        ws = ws.merged(Workspace(yaw_range_deg=yr, given_by={"yaw_range_deg": name}))
    return ws


def _workspace_mapping(doc: dict, source: str) -> tuple[dict, str, str]:
    """The workspace mapping, where it is (for messages) and its name (for the artefact)."""
    name = os.path.basename(source)  # artefacts name files, never machine paths
    if "schema" not in doc:
        return doc, source, name
    ws = (doc.get("robot") or {}).get("workspace")
    if not ws:
        raise InputError(
            f"{source}: no robot.workspace in this {doc['schema']}; "
            "give --workspace-cylinder-mm or --workspace-box-mm"
        )
    return ws, f"{source}: robot.workspace", f"{name}: robot.workspace"


def _check_keys(doc: dict, where: str) -> None:
    """InputError on an unknown key, or a region given in part."""
    unknown = sorted(set(doc) - set(WORKSPACE_KEYS))
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(WORKSPACE_KEYS)})")
    for group, keys in _WORKSPACE_GROUPS.items():
        missing = [k for k in keys if k not in doc]
        if len(missing) < len(keys) and missing:
            raise InputError(f"{where}: missing {missing[0]} (a {group} needs {', '.join(keys)})")


def _vector(doc: dict, key: str, n: int, where: str) -> np.ndarray:
    try:
        v = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError) as err:
        raise InputError(f"{where}: {key}: expected {n} numbers, got {doc[key]!r}") from err
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise InputError(f"{where}: {key}: expected {n} numbers, got {doc[key]!r}")
    return v


def _positive(doc: dict, key: str, where: str) -> float:
    value = doc.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise InputError(f"{where}: {key}: expected a positive number, got {value!r}")
    return float(value)


def workspace_dict(ws: Workspace, dof: int) -> dict:
    """The targets artefact's ``workspace``: the regions in metres and who gave each (empty: none)."""
    out: dict = {}
    if ws.cylinder is not None:
        c = ws.cylinder
        out["cylinder"] = {
            "centre_xy_m": [float(v) for v in c.centre_xy_m],
            "z_min_m": float(c.z_min_m),
            "z_max_m": float(c.z_max_m),
            "radius_m": float(c.radius_m),
        }
    if ws.box is not None:
        out["box"] = {"min_m": [float(v) for v in ws.box.min_m], "max_m": [float(v) for v in ws.box.max_m]}
    if ws.yaw_range_deg is not None and dof == 4:
        out["yaw_range_deg"] = [float(v) for v in ws.yaw_range_deg]
    if out:
        out["given_by"] = {k: v for k, v in sorted(ws.given_by.items()) if k in out}
    return out


def violations(ws: Workspace, base_T_grasp: np.ndarray, base_T_approach: np.ndarray) -> list[str]:
    """Why the grasp (or its approach pose) lies outside the workspace's regions; empty: inside."""
    reasons = []
    for region in (r for r in (ws.cylinder, ws.box) if r is not None):
        why = region.violation(base_T_grasp[:3, 3])
        if why is None and (why := region.violation(base_T_approach[:3, 3])) is not None:
            why = f"approach pose {why}"  # the grasp fits, the way in does not
        if why is not None:
            reasons.append(why)
    return reasons
