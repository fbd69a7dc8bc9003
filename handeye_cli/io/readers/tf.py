"""A tf tree built from a recording: links, chain look-ups interpolated per link, and the tree as text.

Every link is ``parent_T_child`` (``TransformStamped``, ``FrameTransform``),
keyed by its child, since tf gives each frame one parent. A dynamic link is a
time series; a look-up interpolates it at the query stamps, rotation by SLERP
and translation linearly (docs/recordings.md#tf), and refuses to extrapolate, as
tf2 does. Static links (``/tf_static``, ``--static-tf``) hold at every stamp.
A chain between two frames goes up from each to their nearest common ancestor.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io.readers.frames import format_stamp

#: Frame names tried for the robot base and the flange when none is given, in order of preference.
BASE_FRAMES = ("base_link", "base")
FLANGE_FRAMES = ("tool0", "flange", "tool_flange", "ee_link", "end_effector", "tcp")


@dataclass(frozen=True, eq=False)
class Link:
    """One edge of the tree: ``parent_T_child``, static or sampled at stamps."""

    parent: str
    child: str
    static: bool
    stamps_ns: np.ndarray  # (K,) int64, strictly increasing; (1,) for a static link
    parent_T_child: np.ndarray  # (K, 4, 4), metres

    def at(self, stamps_ns: np.ndarray, source: str) -> np.ndarray:
        """``parent_T_child`` at each stamp ``(N,)``, shape ``(N, 4, 4)``; SLERP between samples."""
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        if self.static:
            return np.broadcast_to(self.parent_T_child[0], stamps.shape + (4, 4)).copy()
        first, last = int(self.stamps_ns[0]), int(self.stamps_ns[-1])
        outside = (stamps < first) | (stamps > last)
        if np.any(outside):
            stamp = int(stamps[np.argmax(outside)])
            raise InputError(
                f"{source}: tf link {self.parent} -> {self.child} is known from {format_stamp(first)} "
                f"to {format_stamp(last)}, not at {format_stamp(stamp)} (tf does not extrapolate)"
            )
        if self.stamps_ns.size == 1:
            return np.broadcast_to(self.parent_T_child[0], stamps.shape + (4, 4)).copy()
        k = np.clip(np.searchsorted(self.stamps_ns, stamps, side="right") - 1, 0, self.stamps_ns.size - 2)
        t0 = self.stamps_ns[k]
        # integer differences first: float64 ns stamps since 1970 carry only ~0.1 us
        s = (stamps - t0).astype(float) / (self.stamps_ns[k + 1] - t0).astype(float)
        return se3.interpolate_T(self.parent_T_child[k], self.parent_T_child[k + 1], s)


class TfBuilder:
    """Collects transforms as a reader meets them, then builds a :class:`TfTree`."""

    def __init__(self, source: str) -> None:
        self._source = source
        # child -> (parent, static, [stamp_ns], [translation_m (3,)], [quat_xyzw (4,)])
        self._links: dict[str, tuple[str, bool, list[int], list, list]] = {}
        self.warnings: list[str] = []
        self._warned: set[str] = set()

    def add(self, stamp_ns: int, parent: str, child: str, translation_m, quat_xyzw, *, static: bool) -> None:
        """Add one ``parent_T_child`` sample; frame ids lose tf1's leading slash."""
        parent, child = parent.lstrip("/"), child.lstrip("/")
        entry = self._links.get(child)
        if entry is None:
            entry = self._links[child] = (parent, static, [], [], [])
        elif entry[0] != parent or entry[1] != static:
            # tf gives a frame one parent; a second one is a misconfigured publisher
            if child not in self._warned:
                self._warned.add(child)
                kind = "static" if static else "dynamic"
                self.warnings.append(
                    f"{self._source}: tf frame '{child}' has parent '{entry[0]}' and also a {kind} "
                    f"parent '{parent}'; kept the first"
                )
            return
        entry[2].append(int(stamp_ns))
        entry[3].append(translation_m)
        entry[4].append(quat_xyzw)

    def add_static(self, static_tf: dict | list, name: str = "static_tf") -> None:
        """Add fixed links ``{parent, child, translation_m, quat_xyzw}`` (a list, or under ``transforms``).

        Raises
        ------
        InputError
            Naming the entry that is not a link.
        """
        from handeye_cli import model

        entries = static_tf.get("transforms") if isinstance(static_tf, dict) else static_tf
        if not isinstance(entries, list):
            raise InputError(f"{name}: expected a list of {{parent, child, translation_m, quat_xyzw}}")
        for i, entry in enumerate(entries):
            where = f"{name}[{i}]"
            if not isinstance(entry, dict) or not all(
                isinstance(entry.get(k), str) for k in ("parent", "child")
            ):
                raise InputError(f"{where}: expected parent and child frame names")
            T = model.pose_from_dict(entry, where)
            self.add(
                0,
                entry["parent"],
                entry["child"],
                T[:3, 3],
                se3.quat_xyzw_from_matrix(T[:3, :3]),
                static=True,
            )

    def build(self) -> TfTree:
        links = {}
        for child, (parent, static, stamps, translations, quats) in self._links.items():
            stamps_ns = np.asarray(stamps, dtype=np.int64)
            if static:  # latched: the last one published holds
                keep = np.array([stamps_ns.size - 1])
            else:
                order = np.argsort(stamps_ns, kind="stable")
                # a stamp published twice keeps its last sample
                last = np.append(stamps_ns[order][1:] != stamps_ns[order][:-1], True)
                keep = order[last]
            R = se3.matrix_from_quat_xyzw(np.asarray(quats, dtype=float)[keep])
            T = se3.make_T(R, np.asarray(translations, dtype=float)[keep])
            links[child] = Link(parent, child, static, stamps_ns[keep], T)
        return TfTree(links, self._source)


class TfTree:
    """Look-ups and text for a set of :class:`Link`, keyed by child frame."""

    def __init__(self, links: dict[str, Link], source: str) -> None:
        self.links = links
        self._source = source

    @property
    def frames(self) -> set[str]:
        return {f for link in self.links.values() for f in (link.parent, link.child)}

    def _up(self, frame: str) -> list[Link]:
        """Links from ``frame`` up to its root."""
        path, seen = [], {frame}
        while frame in self.links:
            link = self.links[frame]
            path.append(link)
            frame = link.parent
            if frame in seen:  # a loop cannot come from tf, but a hand-written static_tf can hold one
                raise InputError(f"{self._source}: tf frames form a loop through '{frame}' ({self.text()})")
            seen.add(frame)
        return path

    def chain(self, parent: str, child: str) -> tuple[list[Link], list[Link]]:
        """Links from the common ancestor down to ``parent`` and down to ``child``.

        Raises
        ------
        InputError
            If a frame is unknown or the two are not connected; the message holds the tree.
        """
        for frame in (parent, child):
            if frame not in self.frames:
                raise InputError(f"{self._source}: no tf frame '{frame}' (tf tree: {self.text()})")
        up_parent, up_child = self._up(parent), self._up(child)
        root_parent = up_parent[-1].parent if up_parent else parent
        root_child = up_child[-1].parent if up_child else child
        if root_parent != root_child:
            raise InputError(
                f"{self._source}: tf frames '{parent}' and '{child}' are not connected "
                f"(tf tree: {self.text()})"
            )
        # drop the shared part above the nearest common ancestor
        while up_parent and up_child and up_parent[-1] is up_child[-1]:
            up_parent.pop()
            up_child.pop()
        return up_parent[::-1], up_child[::-1]

    def lookup(self, parent: str, child: str, stamps_ns: Iterable[int]) -> np.ndarray:
        """``parent_T_child`` at each stamp, every link interpolated there.

        Parameters
        ----------
        parent, child : str
            Frame ids.
        stamps_ns : iterable of int
            Query stamps, integer ns.

        Returns
        -------
        ndarray, shape (N, 4, 4)
            ``parent_T_child``, metres.

        Raises
        ------
        InputError
            If the frames are not connected or a dynamic link has no data around a stamp.
        """
        stamps = np.asarray(list(stamps_ns), dtype=np.int64)
        down_parent, down_child = self.chain(parent, child)
        ancestor_T_parent = np.broadcast_to(np.eye(4), stamps.shape + (4, 4))
        for link in down_parent:
            ancestor_T_parent = ancestor_T_parent @ link.at(stamps, self._source)
        ancestor_T_child = np.broadcast_to(np.eye(4), stamps.shape + (4, 4))
        for link in down_child:
            ancestor_T_child = ancestor_T_child @ link.at(stamps, self._source)
        return se3.invert_T(ancestor_T_parent) @ ancestor_T_child

    def common_stamps(self, parent: str, child: str) -> np.ndarray:
        """Stamps of the chain's dynamic links, where all of them are known (no extrapolation).

        Raises
        ------
        InputError
            If the chain holds no dynamic link (it gives no robot motion) or its links never overlap.
        """
        down_parent, down_child = self.chain(parent, child)
        dynamic = [link for link in down_parent + down_child if not link.static]
        if not dynamic:
            raise InputError(
                f"{self._source}: tf chain {parent} -> {child} holds only static links, so it gives no "
                f"robot motion (tf tree: {self.text()})"
            )
        start = max(int(link.stamps_ns[0]) for link in dynamic)
        end = min(int(link.stamps_ns[-1]) for link in dynamic)
        stamps = np.unique(np.concatenate([link.stamps_ns for link in dynamic]))
        stamps = stamps[(stamps >= start) & (stamps <= end)]
        if stamps.size == 0:
            spans = ", ".join(
                f"{link.parent} -> {link.child} {format_stamp(int(link.stamps_ns[0]))}.."
                f"{format_stamp(int(link.stamps_ns[-1]))}"
                for link in dynamic
            )
            raise InputError(
                f"{self._source}: the dynamic links of {parent} -> {child} never overlap ({spans})"
            )
        return stamps

    def find_chain(self, base: str | None = None, flange: str | None = None) -> tuple[str, str]:
        """The one (base, flange) pair joined by the tree, each frame given or a well-known name.

        Parameters
        ----------
        base, flange : str, optional
            A frame fixed by the caller; the other is sought among ``BASE_FRAMES``
            / ``FLANGE_FRAMES``.

        Raises
        ------
        InputError
            If none or several pairs fit; the message lists them and the tree.
        """
        frames = self.frames
        for given in (base, flange):
            if given is not None and given not in frames:
                raise InputError(f"{self._source}: no tf frame '{given}' (tf tree: {self.text()})")
        bases = [base] if base is not None else [f for f in BASE_FRAMES if f in frames]
        flanges = [flange] if flange is not None else [f for f in FLANGE_FRAMES if f in frames]
        fits = []
        for b in bases:
            for f in flanges:
                try:
                    self.chain(b, f)
                except InputError:
                    continue
                fits.append((b, f))
        if len(fits) == 1:
            return fits[0]
        if not fits:
            wanted_base = base or f"a base frame ({', '.join(BASE_FRAMES)})"
            wanted_flange = flange or f"a flange frame ({', '.join(FLANGE_FRAMES)})"
            raise InputError(
                f"{self._source}: no tf chain from {wanted_base} to {wanted_flange}; pass --base-frame and "
                f"--flange-frame (tf tree: {self.text()})"
            )
        found = ", ".join(f"{b} -> {f}" for b, f in fits)
        raise InputError(
            f"{self._source}: {len(fits)} tf chains could be the robot ({found}); pass --base-frame and "
            f"--flange-frame (tf tree: {self.text()})"
        )

    def text(self) -> str:
        """The tree on one line: every root-to-leaf path, ``-(static)->`` marking static links."""
        if not self.links:
            return "empty, no transforms"
        children: dict[str, list[str]] = {}
        for link in self.links.values():
            children.setdefault(link.parent, []).append(link.child)
        roots = sorted(self.frames - set(self.links))
        paths: list[str] = []

        def walk(frame: str, text: str) -> None:
            below = sorted(children.get(frame, []))
            if not below:
                paths.append(text)
            for child in below:
                arrow = " -(static)-> " if self.links[child].static else " -> "
                walk(child, text + arrow + child)

        for root in roots:
            walk(root, root)
        return "; ".join(paths)
