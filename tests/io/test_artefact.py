"""Artefact files: codec by suffix, stdio, atomic writes that never damage a good file, provenance."""

from __future__ import annotations

import copy
import io
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from handeye_cli import __version__
from handeye_cli.errors import InputError
from handeye_cli.io import artefact, mcap_codec, yaml_codec

FIXTURES = Path(__file__).parent / "fixtures"
SCHEMAS = FIXTURES / "schemas"


@pytest.fixture
def doc() -> dict:
    return yaml_codec.load((FIXTURES / "example.yaml").read_bytes(), "example.yaml")


def write(path: Path | str, doc: dict) -> None:
    artefact.write_artefact(path, doc, schema_dir=SCHEMAS)


def read(path: Path | str, kind: str | None = "example") -> dict:
    return artefact.read_artefact(path, kind, schema_dir=SCHEMAS)


def feed_stdin(monkeypatch: pytest.MonkeyPatch, data: bytes) -> threading.Thread:
    """Make sys.stdin a real (non-seekable) pipe that a thread fills with ``data``."""
    read_fd, write_fd = os.pipe()

    def feed() -> None:
        with os.fdopen(write_fd, "wb") as sink:
            sink.write(data)

    thread = threading.Thread(target=feed)
    thread.start()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(os.fdopen(read_fd, "rb")))
    return thread


def capture_stdout(monkeypatch: pytest.MonkeyPatch) -> io.BytesIO:
    sink = io.BytesIO()
    monkeypatch.setattr(sys, "stdout", io.TextIOWrapper(sink))
    return sink


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".mcap"])
def test_write_read_write_gives_identical_bytes(tmp_path, doc, suffix):
    first, second = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
    write(first, doc)
    assert read(first) == doc
    write(second, read(first))
    assert first.read_bytes() == second.read_bytes()


def test_suffix_chooses_the_codec(tmp_path, doc):
    write(tmp_path / "a.yaml", doc)
    write(tmp_path / "a.MCAP", doc)
    assert (tmp_path / "a.yaml").read_bytes().startswith(b"schema: handeye/example/1\n")
    assert (tmp_path / "a.MCAP").read_bytes().startswith(mcap_codec.MAGIC)


@pytest.mark.parametrize("fmt", ["yaml", "mcap"])
def test_read_from_stdin_pipe_sniffs_the_format(monkeypatch, doc, fmt):
    data = artefact.encode_artefact(doc, fmt, schema_dir=SCHEMAS)
    thread = feed_stdin(monkeypatch, data)
    assert read("-") == doc
    thread.join()
    # stdin is read once: hashing it afterwards sees the same bytes
    assert artefact.sha256_of("-") == artefact.sha256_of(data)


def test_read_mcap_from_a_shell_pipe(tmp_path, doc):
    path = tmp_path / "a.mcap"
    write(path, doc)
    code = (
        "import json, sys; from handeye_cli.io.artefact import read_artefact; "
        f"json.dump(read_artefact('-', 'example', schema_dir={str(SCHEMAS)!r}), sys.stdout)"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], input=path.read_bytes(), capture_output=True, check=True, timeout=60
    )
    assert json.loads(result.stdout) == doc


def test_write_to_stdout_is_yaml(monkeypatch, doc):
    sink = capture_stdout(monkeypatch)
    write("-", doc)
    assert sink.getvalue() == yaml_codec.dump(doc)


def test_failed_write_to_stdout_writes_nothing(monkeypatch, doc):
    sink = capture_stdout(monkeypatch)
    doc["frames"][0]["stamp_ns"] = "soon"
    with pytest.raises(InputError, match=r"^-: frames\[0\]\.stamp_ns: 'soon' is not of type 'integer'$"):
        write("-", doc)
    sys.stdout.flush()
    assert sink.getvalue() == b""


def test_unknown_suffix_lists_the_supported_ones(tmp_path, doc):
    with pytest.raises(InputError) as caught:
        write(tmp_path / "calib.json", doc)
    expected = f"{tmp_path / 'calib.json'}: unsupported file type '.json' (use .yaml, .yml, .mcap)"
    assert str(caught.value) == expected
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError, match=r"unsupported file type '\(none\)'"):
        read(tmp_path / "calib")


def test_missing_file(tmp_path):
    with pytest.raises(InputError) as caught:
        read(tmp_path / "nope.yaml")
    assert str(caught.value) == f"{tmp_path / 'nope.yaml'}: no such file"


def test_directory_instead_of_file(tmp_path):
    folder = tmp_path / "calib.yaml"
    folder.mkdir()
    with pytest.raises(InputError, match="calib.yaml: is a directory, expected an artefact file"):
        read(folder)
    with pytest.raises(InputError, match="calib.yaml: is a directory; give a file name"):
        write(folder, yaml_codec.load((FIXTURES / "example.yaml").read_bytes(), "x"))


def test_unreadable_file(tmp_path, doc, monkeypatch):
    path = tmp_path / "secret.yaml"
    write(path, doc)

    def denied(self):
        raise PermissionError(13, "Permission denied", str(self))

    # chmod 0 does not stop root (CI runs as root): refuse the read the way the OS would
    monkeypatch.setattr(Path, "read_bytes", denied)
    with pytest.raises(InputError, match="secret.yaml: not readable"):
        read(path)


def test_wrong_kind_on_read(tmp_path, doc):
    write(tmp_path / "a.mcap", doc)
    with pytest.raises(InputError) as caught:
        read(tmp_path / "a.mcap", kind="calibration")
    assert str(caught.value) == f"{tmp_path / 'a.mcap'}: expected a calibration artefact, got example"


def test_invalid_artefact_leaves_the_existing_file_and_creates_nothing(tmp_path, doc):
    good = tmp_path / "calib.yaml"
    write(good, doc)
    before = good.read_bytes()
    bad = copy.deepcopy(doc)
    bad["base_T_cam"]["quat_xyzw"] = [0.0, 0.0, 0.0, 3.0]
    for target in (good, tmp_path / "new.mcap"):
        with pytest.raises(InputError, match=r"base_T_cam: quaternion norm"):
            write(target, bad)
    assert good.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["calib.yaml"]


def test_failure_while_writing_leaves_no_temp_file_and_the_old_content(tmp_path, doc, monkeypatch):
    good = tmp_path / "calib.yaml"
    write(good, doc)
    before = good.read_bytes()

    def disk_full(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", disk_full)
    doc["name"] = "changed"
    with pytest.raises(InputError, match="calib.yaml: cannot write \\(No space left on device\\)"):
        write(good, doc)
    assert good.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["calib.yaml"]


def test_interrupt_while_writing_leaves_no_temp_file(tmp_path, monkeypatch):
    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        artefact.atomic_write_bytes(tmp_path / "plot.png", b"\x89PNG")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_into_missing_directory(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        artefact.atomic_write_bytes(tmp_path / "missing" / "x.png", b"data")


def test_atomic_write_follows_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        artefact.atomic_write_bytes(tmp_path / "x.bin", b"data")
    finally:
        os.umask(old)
    assert (tmp_path / "x.bin").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "x.bin").read_bytes() == b"data"


def test_sha256_of_bytes_and_file(tmp_path):
    path = tmp_path / "f.bin"
    path.write_bytes(b"abc")
    expected = "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    assert artefact.sha256_of(b"abc") == expected
    assert artefact.sha256_of(path) == expected
    assert artefact.sha256_of(str(path)) == expected


def test_sha256_of_folder_depends_on_names_and_content_only(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for root, order in ((a, ["x.png", "sub/y.png"]), (b, ["sub/y.png", "x.png"])):
        for name in order:
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_bytes(name.encode())
    os.utime(b / "x.png", (0, 0))
    assert artefact.sha256_of(a) == artefact.sha256_of(b)
    (b / "x.png").rename(b / "z.png")
    assert artefact.sha256_of(a) != artefact.sha256_of(b)


def test_provenance_has_basenames_sorted_inputs_and_no_time(tmp_path):
    poses = tmp_path / "run" / "poses.yaml"
    poses.parent.mkdir()
    poses.write_bytes(b"pairs: []\n")
    argv = [
        "solve",
        str(poses),
        "-o",
        "/abs/out/calib.yaml",
        "--topic",
        "/robot/pose",
        f"--config={tmp_path}/cfg.yaml",
        "--solver",
        "kronecker",
        "note with space",
    ]
    params = {"solver": "kronecker", "seed": 0, "nested": {"a": [1]}}
    prov = artefact.make_provenance(argv, params, {str(poses): poses, "-": b"stdin bytes"})
    assert prov == {
        "tool": f"handeye {__version__}",
        "command": "handeye solve poses.yaml -o calib.yaml --topic /robot/pose --config=cfg.yaml "
        "--solver kronecker 'note with space'",
        "parameters": params,
        "inputs": {
            "poses.yaml": artefact.sha256_of(b"pairs: []\n"),
            "stdin": artefact.sha256_of(b"stdin bytes"),
        },
    }
    params["nested"]["a"].append(2)
    assert prov["parameters"]["nested"] == {"a": [1]}
    assert str(tmp_path) not in json.dumps(prov)


def test_provenance_tells_apart_inputs_with_the_same_basename(tmp_path):
    inputs = {"run1/calib.yaml": b"1", "run2/calib.yaml": b"2", "poses.yaml": b"3"}
    prov = artefact.make_provenance(["evaluate", *inputs], {}, inputs)
    assert list(prov["inputs"]) == ["poses.yaml", "run1/calib.yaml", "run2/calib.yaml"]
    assert prov["command"] == "handeye evaluate calib.yaml calib.yaml poses.yaml"


def test_provenance_validates_in_an_artefact(tmp_path, doc):
    doc["provenance"] = artefact.make_provenance(["x"], {"seed": 0}, {"in.yaml": b""})
    write(tmp_path / "a.yaml", doc)
    assert read(tmp_path / "a.yaml")["provenance"] == doc["provenance"]
