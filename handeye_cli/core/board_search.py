"""What is in the images when the spec's board is not: for the "board not found" message (issue 10, item 7).

Run once, on a few images, after every image failed: a chessboard of any
size (``cv2.findChessboardCornersSBWithMeta`` with ``CALIB_CB_LARGER`` from a
3x3 seed returns the whole grid it finds), and ArUco / AprilTag markers of
every predefined dictionary. Numpy in, a sentence out; OpenCV inside.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from handeye_cli.core.board import DICTIONARY_SIZES, MARKER_BOARDS, BoardSpec
from handeye_cli.core.detect import normalise_image

#: Images tried: enough to see a pattern, few enough to stay within seconds.
MAX_IMAGES = 3


def _spec_words(board: BoardSpec) -> str:
    if board.type == "chessboard":
        nx, ny = board.squares_x - 1, board.squares_y - 1
        return f"{nx}x{ny} corners ({board.squares_x}x{board.squares_y} squares)"
    if board.type == "charuco":
        return f"a {board.squares_x}x{board.squares_y}-square charuco board of {board.dictionary}"
    if board.type in MARKER_BOARDS:
        return f"{board.type} of {board.dictionary}, ids from {board.first_marker_id}"
    return f"a {board.squares_x}x{board.squares_y} {board.type} grid"


def describe_found(images: list[np.ndarray], board: BoardSpec) -> str | None:
    """One line saying what the images hold instead of the spec's board, or None if nothing is seen.

    E.g. ``"a 9x6-corner chessboard (10x7 squares) in 3 of 3 images tried; the spec says 8x6
    corners (9x7 squares)"``, or ``"ArUco markers of DICT_4X4_50 (ids 0-16) in 2 of 3 images
    tried; the spec says ..."``.
    """
    import cv2

    images = [normalise_image(img) for img in images[:MAX_IMAGES]]
    if not images:
        return None
    boards: Counter[tuple[int, int]] = Counter()
    markers: dict[str, list[np.ndarray]] = {}
    for grey in images:
        found, corners, meta = cv2.findChessboardCornersSBWithMeta(
            grey, (3, 3), cv2.CALIB_CB_LARGER | cv2.CALIB_CB_NORMALIZE_IMAGE
        )
        if found and meta is not None:
            a, b = meta.shape[1], meta.shape[0]
            if board.type == "chessboard" and (board.squares_x - 1 < board.squares_y - 1) != (a < b):
                a, b = b, a  # in the spec's orientation
            boards[(a, b)] += 1
        best = None
        for name in DICTIONARY_SIZES:
            detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)))
            _, ids, _ = detector.detectMarkers(grey)
            n = 0 if ids is None else len(ids)
            # the dictionary with the most markers (small dictionaries are subsets of larger ones)
            if n >= 2 and (best is None or n > best[1]):
                best = (name, n, ids.ravel())
        if best is not None:
            markers.setdefault(best[0], []).append(best[2])
    tried = f"of {len(images)} images tried"
    spec = f"the spec says {_spec_words(board)}"
    parts = []
    # a ChArUco board or a marker grid also reads as a small chessboard: markers say more
    for (a, b), n in boards.most_common(0 if markers else 1):
        article = "an" if str(a).startswith("8") or a in (11, 18) else "a"
        parts.append(f"{article} {a}x{b}-corner chessboard ({a + 1}x{b + 1} squares) in {n} {tried}")
    if markers:
        name, seen = max(markers.items(), key=lambda kv: len(kv[1]))
        ids = np.unique(np.concatenate(seen))
        parts.append(f"{name} markers (ids {ids.min()}-{ids.max()}) in {len(seen)} {tried}")
    if not parts:
        return None
    return "; ".join(parts) + f"; {spec}"
