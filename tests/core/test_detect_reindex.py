"""The two-reading re-indexing shortcut (reindex._reindex_two_readings) decides as the general path does.

The general path fits a homography for each of the four symmetries of an odd x even chessboard
and samples the colours of both readings that face the camera; the shortcut fits one to three and
samples once. Same ids and the same reason on every order a detector returns, on the board seen
from behind (a mirrored image), with its colours inverted, and on grids one square off.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import reindex
from handeye_cli.core.board import BoardSpec
from handeye_cli.core.render import render_view
from handeye_cli.core.se3 import Rx, Rz, apply_T, make_T, matrix_from_rotvec
from tests.cameras import PINHOLE

BOARD = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25)
VIEWS = [
    make_T(Rz(2.5) @ Rx(0.35), [-0.09, -0.07, 0.5]),
    make_T(matrix_from_rotvec([0.715, -0.624, -2.745]), [0.047, 0.128, 0.53]),
]


def _cases():
    texture = BOARD.render_texture(4.0)
    obj = BOARD.object_points()
    for k, view in enumerate(VIEWS):
        image = render_view(PINHOLE, view, BOARD, *texture, rng=np.random.default_rng(k))
        truth = PINHOLE.project(apply_T(view, obj))
        mirrored = truth * [-1, 1] + [image.shape[1] - 1, 0]
        for order in reindex._grid_symmetries(obj[:, :2]):
            yield f"view{k}", image, truth[order]
            yield f"view{k}-inverted", 255 - image, truth[order]
            yield f"view{k}-behind", image[:, ::-1].copy(), mirrored[order]
        for shift in ((1, 0), (0, 1), (-1, 0), (0, -1)):
            shifted = PINHOLE.project(apply_T(view, obj + np.array([*shift, 0.0]) * BOARD.square_m))
            yield f"view{k}-shift{shift}", image, shifted
        yield f"view{k}-flat-grey", np.full_like(image, 128), truth


@pytest.fixture(scope="module")
def cases():
    return list(_cases())


def test_shortcut_applies_to_this_board_only_where_it_holds():
    assert reindex._two_readings(BOARD)
    symmetric = BoardSpec(type="chessboard", squares_x=9, squares_y=7, square_mm=25)  # 8x6 inner corners
    assert symmetric.half_turn_symmetric and not reindex._two_readings(symmetric)
    circles = BoardSpec(type="circles_asymmetric", squares_x=4, squares_y=11, square_mm=20)
    assert not reindex._two_readings(circles)


def test_shortcut_gives_the_general_paths_ids_and_reasons(cases, monkeypatch):
    fast = [reindex._reindex_grid(image, corners, BOARD, PINHOLE) for _, image, corners in cases]
    monkeypatch.setattr(reindex, "_two_readings", lambda board: False)
    general = [reindex._reindex_grid(image, corners, BOARD, PINHOLE) for _, image, corners in cases]
    reasons = set()
    for (name, _, _), (ids_f, why_f), (ids_g, why_g) in zip(cases, fast, general, strict=True):
        assert why_f == why_g, name
        reasons.add(why_g)
        if why_g is None:
            np.testing.assert_array_equal(ids_f, ids_g, err_msg=name)
    # the cases reach acceptance and both refusals, so the comparison covers every branch's outcome
    assert reasons == {None, "board_size_mismatch", "ambiguous_orientation"}
