"""The bad-input checks of issue 12 unit by unit (the corpus itself: tests/cli/test_corpus.py)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from handeye_cli.cli.app import app

ROOT = Path(__file__).parent.parent.parent


# --- the input-identity and option checks, unit by unit ------------------------------------------


def test_check_paths_sees_through_every_spelling(tmp_path, monkeypatch):
    from handeye_cli.cli._common import check_paths
    from handeye_cli.errors import InputError

    monkeypatch.chdir(tmp_path)
    data = tmp_path / "k.yaml"
    data.write_bytes(b"x")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sym.yaml").symlink_to(data)
    os.link(data, tmp_path / "hard.yaml")
    rec = tmp_path / "rec"
    rec.mkdir()
    for out in ["k.yaml", "./k.yaml", "sub/../k.yaml", str(data), "sym.yaml", "hard.yaml"]:
        with pytest.raises(InputError, match="is the input"):
            check_paths([Path("k.yaml")], [Path(out)])
    with pytest.raises(InputError, match="inside the input folder"):
        check_paths([rec], [rec / "detections.yaml"])
    with pytest.raises(InputError, match="holds the input"):
        check_paths([data], [tmp_path])
    with pytest.raises(InputError, match="its own file"):
        check_paths([], [Path("a.yaml"), Path("./a.yaml")])
    with pytest.raises(InputError, match="nope.yaml: no such file"):
        check_paths([Path("nope.yaml")], [Path("out.yaml")])
    check_paths([Path("k.yaml"), Path("-"), None], [Path("out.yaml"), Path("-"), None])  # fine


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--robot-sigma-mm", "nan"], "--robot-sigma-mm nan: must be a finite number"),
        (["--robot-sigma-mm", "-0.1"], "--robot-sigma-mm -0.1: must not be negative"),
        (["--cam-sigma-deg", "inf"], "--cam-sigma-deg inf: must be a finite number"),
        (["--dof", "7"], "--dof 7: must be an integer from 4 to 6"),
    ],
)
def test_option_values_are_checked_before_reading(tmp_path, args, fragment):
    # the pose file does not exist: the option is named first, as nothing is read before the checks
    result = CliRunner().invoke(
        app, ["solve", str(tmp_path / "k.yaml"), "-o", str(tmp_path / "c.yaml"), *args]
    )
    assert result.exit_code == 2
    assert fragment in result.stderr


def test_signed_options_may_be_negative(tmp_path):
    result = CliRunner().invoke(
        app,
        ["solve", str(tmp_path / "nope.yaml"), "-o", str(tmp_path / "c.yaml"), "--target-height-mm", "-45"],
    )
    assert result.exit_code == 2 and "nope.yaml: no such file" in result.stderr


def test_config_file_values_are_checked_too(tmp_path):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("robot-sigma-mm: .nan\n")
    result = CliRunner().invoke(
        app, ["solve", str(tmp_path / "k.yaml"), "-o", str(tmp_path / "c.yaml"), "--config", str(cfg)]
    )
    assert result.exit_code == 2 and "--robot-sigma-mm nan" in result.stderr


def test_detect_names_the_recording_when_no_image_has_the_board(tmp_path):
    """Issue 12 (messages): every frame failing said "no image has both ..." without the recording."""
    source = ROOT / "sample_data" / "eih_arm6_stereo" / "session"
    rec = tmp_path / "session"
    shutil.copytree(source, rec)
    for image in (rec / "images").iterdir():
        image.write_bytes(b"not an image\n")
    out = tmp_path / "det.yaml"
    result = CliRunner().invoke(app, ["detect", str(rec), "-o", str(out), "-q", "-j", "1"])
    assert result.exit_code == 1, result.stderr
    assert result.stderr.strip() == (
        f"handeye detect: {rec}: no image has both the board and a robot pose (reasons: decode_failed)"
    )
    assert not out.exists()
