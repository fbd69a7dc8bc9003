"""Pose sets derived from a view without decoding again (subset, without, with_document), the decoded
reference, and the stages that take and return views (filter, grasp, evaluate), on the simulator's session
of the stereo arm's sample scenario.

Every derived view is compared with an independent decoding of the dict it stands for
(``PoseSet.from_doc`` of the sub-dict, as the stages built it before), exactly.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io import yaml_codec
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.views import Calibration, Detections, PoseSet
from handeye_cli.io.views_rig import plain_copy
from handeye_cli.stages import filter as filter_stage
from handeye_cli.stages import simulate as sim
from tests.examples import PROVENANCE

STEREO = Path(__file__).resolve().parents[2] / "sample_data" / "eih_arm6_stereo"


@pytest.fixture(scope="module")
def session():
    scenario = read_artefact(STEREO / "scenario.yaml", "scenario")
    return sim.run(scenario, source="scenario.yaml", seed=0)


@pytest.fixture(scope="module")
def poseset(session) -> dict:
    return sim.poseset_doc(session, PROVENANCE)


def _same(a: PoseSet, b: PoseSet) -> None:
    """The same pose set, to the bit."""
    assert a.indices == b.indices and a.configuration is b.configuration and a.dof == b.dof
    np.testing.assert_array_equal(a.base_T_flange, b.base_T_flange)
    np.testing.assert_array_equal(a.cam_T_target, b.cam_T_target)
    if b.cov_cam_T_target is None:
        assert a.cov_cam_T_target is None
    else:
        np.testing.assert_array_equal(a.cov_cam_T_target, b.cov_cam_T_target)
    assert a.raw == b.raw


def test_subset_is_the_sub_dict_decoded(poseset):
    view = PoseSet.from_doc(poseset, "poses.yaml")
    assert view.corners is view.corners and view.rig is view.rig  # decoded, then shared below
    sub = view.subset([5, 1, 3, 3])
    keep = {view.indices[k] for k in (1, 3, 5)}
    expected = {**poseset, "frames": [f for f in poseset["frames"] if f["index"] in keep]}  # as evaluate did
    _same(sub, PoseSet.from_doc(expected, "poses.yaml"))
    assert sub.indices == [view.indices[k] for k in (1, 3, 5)]  # the pose set's order, each once
    assert sub.rig is view.rig and sub.corners is view.corners
    assert all(a is b for a, b in zip(sub.raw["frames"], expected["frames"], strict=True))  # not copied
    with pytest.raises(ValueError, match="read-only"):
        sub.base_T_flange[0, 0, 0] = 2.0
    assert view.raw is poseset and len(view.indices) == len(poseset["frames"])  # the pose set is as it was


def test_subset_covariances_where_only_some_frames_have_them(poseset):
    doc = copy.deepcopy(poseset)
    for k, f in enumerate(doc["frames"]):
        for o in f["observations"]:
            o.pop("cov_cam_T_target", None)
            if k % 2:
                o["cov_cam_T_target"] = (np.eye(6) * 1e-6 * (k + 1)).tolist()
    view = PoseSet.from_doc(doc, "poses.yaml")
    assert view.cov_cam_T_target is None
    odd = view.subset(np.arange(1, len(view.indices), 2))
    assert odd.cov_cam_T_target is not None and odd.cov_cam_T_target.shape == (len(odd.indices), 6, 6)
    _same(odd, PoseSet.from_doc(odd.raw, "poses.yaml"))
    assert odd.cov_cam_T_target[0, 0, 0] == pytest.approx(2e-6)
    assert view.subset([0, 1]).cov_cam_T_target is None


def test_without_leaves_out_a_key_and_shares_the_poses(poseset):
    doc = {**poseset, "constraints": {"target_height_m": 0.05}}
    view = PoseSet.from_doc(doc, "poses.yaml")
    assert len(view.reference) == 2
    bare = view.without("constraints")
    assert "constraints" not in bare.raw and "constraints" in view.raw
    assert bare.base_T_flange is view.base_T_flange and bare.indices == view.indices
    _same(bare, PoseSet.from_doc({k: v for k, v in doc.items() if k != "constraints"}, "poses.yaml"))
    with pytest.raises(ValueError, match="frames"):
        view.without("frames")
    assert bare.reference is view.reference  # decoded once, shared
    assert dict(view.without("reference").reference) == {}  # not shared where its entry goes


def test_reference_is_decoded_once_and_named(poseset):
    view = PoseSet.from_doc(poseset, "poses.yaml")
    ref = poseset["reference"]
    assert set(view.reference) == {"flange_T_cam", "base_T_target"} and view.reference is view.reference
    for k, T in view.reference.items():
        R = se3.matrix_from_quat_xyzw(np.asarray(ref[k]["quat_xyzw"]))
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-15)
        np.testing.assert_array_equal(T[:3, 3], ref[k]["translation_m"])
    bad = copy.deepcopy(poseset)
    bad["reference"]["base_T_target"]["quat_xyzw"] = [0, 0, 0, 3.0]
    with pytest.raises(InputError, match=r"^poses\.yaml: reference\.base_T_target: quaternion norm is 3"):
        dict(PoseSet.from_doc(bad, "poses.yaml").reference)
    assert dict(PoseSet.from_doc({k: v for k, v in poseset.items() if k != "reference"}, "p").reference) == {}


def test_filter_returns_the_pose_set_it_writes(session):
    detections = Detections.from_doc(sim.detections_doc(session, PROVENANCE), "detections.yaml")
    options = filter_stage.FilterOptions(max_poses=8)
    out = filter_stage.run(detections, options=options, provenance=PROVENANCE)
    assert isinstance(out, PoseSet) and out.source == "detections.yaml"
    written = yaml_codec.load(yaml_codec.dump(out.to_dict()), "poses.yaml")
    _same(out, PoseSet.from_doc(written, "poses.yaml"))  # its arrays are the written poses'
    assert len(out.indices) == 8 and out.indices == sorted(out.indices)
    assert sum(d["reason"] == "not_selected" for d in out.raw["dropped"]) > 0
    # a pose set through filter again: the same frames and poses (nothing left to drop)
    again = filter_stage.run(PoseSet.from_doc(written, "poses.yaml"), options=options, provenance=PROVENANCE)
    np.testing.assert_array_equal(again.cam_T_target, out.cam_T_target)
    with pytest.raises(ValueError, match="not the pose set's"):
        out.with_document({**written, "frames": written["frames"][::-1]}, range(len(out.indices)))


def test_filter_drops_a_pose_set_frame_without_the_reference_camera(poseset):
    doc = copy.deepcopy(poseset)
    lost = doc["frames"][2]
    lost["observations"] = [o for o in lost["observations"] if o["camera_id"] != "cam0"]
    assert lost["observations"]
    options = filter_stage.FilterOptions(ransac=False, conventions=False)
    out = filter_stage.run(PoseSet.from_doc(doc, "poses.yaml"), options=options, provenance=PROVENANCE)
    assert lost["index"] not in out.indices and len(out.indices) == len(doc["frames"]) - 1
    rows = [d for d in out.raw["dropped"] if d["index"] == lost["index"]]
    assert [d["reason"] for d in rows] == ["no_reference_camera"] * len(lost["observations"])


def test_to_dict_is_an_independent_copy(poseset):
    view = PoseSet.from_doc(poseset, "poses.yaml")
    out = view.to_dict()
    assert out == poseset and out is not poseset
    out["frames"][0]["observations"][0]["cam_T_target"]["translation_m"][0] = 99.0
    out["frames"].pop()
    assert view.raw == copy.deepcopy(poseset) and len(view.raw["frames"]) == len(view.indices)
    assert view.raw["frames"][0]["observations"][0]["cam_T_target"]["translation_m"][0] != 99.0
    odd = {"a": (1, [2.0]), "b": [None, True, "s"]}  # a tuple (never in a YAML artefact) is copied too
    copied = plain_copy(odd)
    assert copied == odd and copied["a"][1] is not odd["a"][1]


def test_solve_returns_the_calibration_it_writes_and_solves_a_subset_as_its_dict(poseset):
    from handeye_cli.stages import solve as solve_stage

    view = PoseSet.from_doc(poseset, "poses.yaml")
    options = solve_stage.SolveOptions(refine=False)
    calib = solve_stage.run(view, options=options, provenance=PROVENANCE)
    assert isinstance(calib, Calibration) and calib.source == "poses.yaml"
    written = Calibration.from_doc(yaml_codec.load(yaml_codec.dump(calib.to_dict()), "c.yaml"), "c.yaml")
    for a, b in zip(calib.unknowns(), written.unknowns(), strict=True):
        np.testing.assert_array_equal(a, b)  # the view's X and Y are the written ones
    truth = view.reference["flange_T_cam"]
    assert np.linalg.norm(calib.X[:3, 3] - truth[:3, 3]) < 0.01  # the simulator's answer, to the noise
    # a subset (a fold of `evaluate`): as solving its dict decoded afresh, to the bit
    positions = np.arange(0, len(view.indices), 2)
    sub = solve_stage.run(view.subset(positions), options=options, provenance={})
    keep = {view.indices[k] for k in positions}
    fresh = {**poseset, "frames": [f for f in poseset["frames"] if f["index"] in keep]}
    assert sub.to_dict() == solve_stage.run(PoseSet.from_doc(fresh, "p"), options=options, provenance={}).raw
    far = calib.to_dict()
    far["flange_T_cam"]["translation_m"] = [30.0, 0.0, 0.0]
    with pytest.raises(InputError, match=r"^c\.yaml: the solution puts flange_T_cam 30\.0 m away"):
        solve_stage.check_distances(Calibration.from_doc(far, "c.yaml"))
