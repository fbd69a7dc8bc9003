"""Read and write artefacts by file suffix, atomically, with provenance (docs/pipeline.md).

* ``.yaml`` / ``.yml`` go through :mod:`~handeye_cli.io.yaml_codec`, ``.mcap``
  through :mod:`~handeye_cli.io.mcap_codec`; both hold the same dict.
* ``-`` is stdin or stdout. On stdin the format is sniffed (MCAP magic, else
  YAML); on stdout artefacts are YAML, the format people read in a pipe.
* Every artefact is validated on read and on write
  (:func:`~handeye_cli.io.schema.validate`).
* Writes are built fully in memory, then land atomically (temp file in the
  target's directory, fsync, ``os.replace``): a failed run leaves neither a
  partial file nor a damaged previous one.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import os
import secrets
import shlex
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path

from handeye_cli import __version__
from handeye_cli.errors import InputError
from handeye_cli.io import schema as schema_mod
from handeye_cli.io import yaml_codec

#: Suffix -> format; the formats artefacts can be written in.
SUFFIXES: dict[str, str] = {".yaml": "yaml", ".yml": "yaml", ".mcap": "mcap"}
#: Name of standard input / output on the command line.
STDIO = "-"

# Suffixes that mark a command-line argument as a file path, whose directories provenance drops.
_FILE_SUFFIXES = frozenset({*SUFFIXES, ".json", ".csv", ".md", ".png", ".jpg", ".jpeg", ".txt", ".xml"})
_MCAP_MAGIC = b"\x89MCAP0\r\n"  # mcap_codec.MAGIC, repeated so YAML-only runs need not import mcap
_HASH_BLOCK = 1 << 20


# stdin can be read only once, yet a stage reads it (read_artefact) and then hashes it
# (make_provenance): keep what was read, with the stream it came from, for the second use.
_stdin_read: list[tuple[object, bytes]] = []


def _is_stdio(path: str | os.PathLike[str]) -> bool:
    return os.fspath(path) == STDIO


def _read_stdin() -> bytes:
    stream = sys.stdin.buffer
    for source, data in _stdin_read:
        if source is stream:
            return data
    data = stream.read()
    _stdin_read[:] = [(stream, data)]
    return data


def _format_of(path: str | os.PathLike[str]) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        supported = ", ".join(SUFFIXES)
        raise InputError(f"{os.fspath(path)}: unsupported file type {suffix or '(none)'!r} (use {supported})")
    return SUFFIXES[suffix]


def read_bytes(path: str | os.PathLike[str]) -> bytes:
    """The content of a file, or of stdin for ``-`` (read once, then the same bytes again).

    Raises
    ------
    InputError
        Naming the path if it is missing, a directory or unreadable.
    """
    if _is_stdio(path):
        return _read_stdin()
    name = os.fspath(path)
    try:
        return Path(path).read_bytes()
    except FileNotFoundError as err:
        raise InputError(f"{name}: no such file") from err
    except IsADirectoryError as err:
        raise InputError(f"{name}: is a directory, expected an artefact file") from err
    except PermissionError as err:
        raise InputError(f"{name}: not readable (permission denied)") from err
    except OSError as err:
        raise InputError(f"{name}: cannot read ({err.strerror or err})") from err


def decode_artefact(
    data: bytes,
    source: str,
    kind: str | None = None,
    *,
    fmt: str | None = None,
    schema_dir: str | Path | None = None,
) -> dict:
    """Decode and validate artefact bytes.

    Parameters
    ----------
    data : bytes
        File content.
    source : str
        File name for the messages.
    kind : str, optional
        Artefact kind required (``"calibration"``); any if omitted.
    fmt : {"yaml", "mcap"}, optional
        Format; sniffed from the MCAP magic if omitted.
    schema_dir : str or Path, optional
        Directory of ``<kind>.v<N>.json`` files; the package's schemas by default.

    Returns
    -------
    dict
        The validated artefact.

    Raises
    ------
    InputError
        If the bytes do not decode, or the artefact is invalid or of another kind.
    """
    if fmt is None:
        fmt = "mcap" if data.startswith(_MCAP_MAGIC) else "yaml"
    if fmt == "mcap":
        from handeye_cli.io import mcap_codec  # mcap, zstd and lz4 load only when an MCAP is read

        doc = mcap_codec.load(data, source)
    else:
        doc = yaml_codec.load(data, source)
    return schema_mod.validate(doc, source=source, kind=kind, schema_dir=schema_dir)


def read_artefact(
    path: str | os.PathLike[str], kind: str | None = None, *, schema_dir: str | Path | None = None
) -> dict:
    """Read and validate an artefact; the codec follows the suffix, ``-`` reads stdin.

    Parameters
    ----------
    path : str or PathLike
        ``.yaml``, ``.yml`` or ``.mcap`` file, or ``-``.
    kind : str, optional
        Artefact kind required; any if omitted.
    schema_dir : str or Path, optional
        Directory of ``<kind>.v<N>.json`` files; the package's schemas by default.

    Returns
    -------
    dict
        The validated artefact, as stored (write it again for the same bytes).

    Raises
    ------
    InputError
        Unsupported suffix, unreadable file, bad content, or another kind.
    """
    fmt = None if _is_stdio(path) else _format_of(path)
    data = read_bytes(path)
    return decode_artefact(data, os.fspath(path), kind, fmt=fmt, schema_dir=schema_dir)


def encode_artefact(doc: dict, fmt: str, *, schema_dir: str | Path | None = None) -> bytes:
    """Encode an artefact already validated, as ``"yaml"`` or ``"mcap"`` bytes."""
    if fmt == "mcap":
        from handeye_cli.io import mcap_codec

        kind, version = schema_mod.parse_schema_id(doc["schema"], "artefact")
        return mcap_codec.dump(doc, schema_mod.load_schema(kind, version, schema_dir))
    return yaml_codec.dump(doc)


def write_artefact(
    path: str | os.PathLike[str], doc: dict, *, schema_dir: str | Path | None = None, check: bool = True
) -> None:
    """Validate, encode in memory, then write atomically; ``-`` writes YAML to stdout.

    Parameters
    ----------
    path : str or PathLike
        ``.yaml``, ``.yml`` or ``.mcap`` file, or ``-``.
    doc : dict
        The artefact (JSON-compatible, with ``schema`` and ``provenance``).
    schema_dir : str or Path, optional
        Directory of ``<kind>.v<N>.json`` files; the package's schemas by default.
    check : bool
        Validate first. False for a document a stage built from checked inputs, whose output the
        tests check against its schema (``handeye detect``: 0.15 s of 200 frames' run).

    Raises
    ------
    InputError
        Unsupported suffix, invalid artefact, or a target that cannot be written;
        an existing file at ``path`` is then left as it was.
    """
    stdio = _is_stdio(path)
    fmt = "yaml" if stdio else _format_of(path)
    if check:
        schema_mod.validate(doc, source=os.fspath(path), schema_dir=schema_dir)
    data = encode_artefact(doc, fmt, schema_dir=schema_dir)
    if stdio:
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
    else:
        atomic_write_bytes(path, data)


def _open_unique(directory: Path, name: str) -> tuple[int, Path]:
    # Not tempfile.mkstemp: that creates mode 0600, and the temp file becomes the artefact;
    # os.open with 0o666 lets the umask decide, as for any file the user creates.
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    while True:
        candidate = directory / f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(candidate, flags, 0o666), candidate
        except FileExistsError:
            continue


def fsync_directory(directory: str | os.PathLike[str]) -> None:
    """Make a rename in ``directory`` durable (POSIX; a no-op where directories cannot be opened)."""
    if not hasattr(os, "O_DIRECTORY"):
        return
    fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` so that ``path`` only ever holds the old or the new content.

    Parameters
    ----------
    path : str or PathLike
        Target file; its directory must exist.
    data : bytes
        The whole content.

    Raises
    ------
    InputError
        If ``path`` is a directory, its directory is missing, or the write fails
        (permission, disk full); no temp file is left behind.
    """
    target = Path(path)
    name = os.fspath(path)
    if target.is_dir():
        raise InputError(f"{name}: is a directory; give a file name")
    directory = target.parent
    if not directory.is_dir():
        raise InputError(f"{name}: cannot write, directory '{directory}' does not exist")
    try:
        fd, temp = _open_unique(directory, target.name)
    except OSError as err:
        raise InputError(f"{name}: cannot write ({err.strerror or err})") from err
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp, target)
    except BaseException as err:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temp)
        if isinstance(err, OSError):
            raise InputError(f"{name}: cannot write ({err.strerror or err})") from err
        raise
    fsync_directory(directory)


class Batch:
    """Several outputs of one command, landing all or none (see :func:`all_or_nothing`)."""

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []  # (temp file, target)
        self._stdout: list[bytes] = []

    def write_bytes(self, path: str | os.PathLike[str], data: bytes) -> None:
        """Stage ``data`` for ``path`` (``-``: stdout) in a temp file beside it; nothing lands yet."""
        if _is_stdio(path):
            self._stdout.append(data)
            return
        target, name = Path(path), os.fspath(path)
        if target.is_dir():
            raise InputError(f"{name}: is a directory; give a file name")
        if not target.parent.is_dir():
            raise InputError(f"{name}: cannot write, directory '{target.parent}' does not exist")
        try:
            fd, temp = _open_unique(target.parent, target.name)
        except OSError as err:
            raise InputError(f"{name}: cannot write ({err.strerror or err})") from err
        self._staged.append((temp, target))
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
        except OSError as err:
            raise InputError(f"{name}: cannot write ({err.strerror or err})") from err

    def write_artefact(
        self, path: str | os.PathLike[str], doc: dict, *, schema_dir: str | Path | None = None
    ) -> None:
        """Validate and encode ``doc`` as :func:`write_artefact` does, and stage it."""
        fmt = "yaml" if _is_stdio(path) else _format_of(path)
        schema_mod.validate(doc, source=os.fspath(path), schema_dir=schema_dir)
        self.write_bytes(path, encode_artefact(doc, fmt, schema_dir=schema_dir))

    def _discard(self) -> None:
        for temp, _ in self._staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temp)
        self._staged.clear()

    def _commit(self) -> None:
        staged = list(self._staged)
        try:
            for temp, target in staged:
                os.replace(temp, target)
        except OSError as err:
            raise InputError(f"{target}: cannot write ({err.strerror or err})") from err
        finally:
            self._discard()
        for directory in {target.parent for _, target in staged}:
            fsync_directory(directory)
        for data in self._stdout:
            sys.stdout.buffer.write(data)
        if self._stdout:
            sys.stdout.buffer.flush()


@contextlib.contextmanager
def all_or_nothing() -> Iterator[Batch]:
    """Stage a command's outputs, then land them together when the block ends without error.

    Every output is written in full to a temp file beside its target first; if
    anything in the block raises, every temp file is removed and no target (nor
    stdout) was touched. Writes done directly in the block (a recording) should
    come last in it, after everything else is staged.
    """
    batch = Batch()
    try:
        yield batch
    except BaseException:
        batch._discard()
        raise
    batch._commit()


def _sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        while block := handle.read(_HASH_BLOCK):
            digest.update(block)
    return digest.hexdigest()


def sha256_of(path_or_bytes: bytes | str | os.PathLike[str]) -> str:
    """Content hash ``sha256:<hex>`` of bytes, a file, a directory tree, or stdin (``-``).

    A directory (a recording folder) hashes the sorted list of its files'
    relative paths and hashes, so it depends on content and names, never on
    timestamps or the order the file system lists them in. ``-`` hashes what
    :func:`read_bytes` read from stdin.

    Raises
    ------
    InputError
        If the path cannot be read.
    """
    if isinstance(path_or_bytes, (bytes, bytearray, memoryview)):
        return "sha256:" + hashlib.sha256(path_or_bytes).hexdigest()
    if _is_stdio(path_or_bytes):
        return "sha256:" + hashlib.sha256(_read_stdin()).hexdigest()
    path = Path(path_or_bytes)
    try:
        if not path.is_dir():
            return "sha256:" + _sha256_file(path)
        files = sorted(p for p in path.rglob("*") if p.is_file())
        listing = "".join(f"{p.relative_to(path).as_posix()}\0{_sha256_file(p)}\n" for p in files)
    except OSError as err:
        raise InputError(f"{os.fspath(path_or_bytes)}: cannot read ({err.strerror or err})") from err
    return "sha256:" + hashlib.sha256(listing.encode("utf-8")).hexdigest()


def _display_names(paths: list[str]) -> dict[str, str]:
    # Basenames, as docs/pipeline.md#provenance asks (no machine paths in artefacts); where two inputs share a
    # basename (run1/calib.yaml, run2/calib.yaml) keep as many parent parts as tell them apart.
    parts = {p: ("stdin",) if p == STDIO else Path(p).parts or (p,) for p in paths}
    depth = dict.fromkeys(paths, 1)
    while True:
        names = {p: "/".join(parts[p][-depth[p] :]) for p in paths}
        clashing = {p for p in paths if list(names.values()).count(names[p]) > 1 and depth[p] < len(parts[p])}
        if not clashing:
            return names
        for p in clashing:
            depth[p] += 1


def _strip_directories(arg: str, inputs: Mapping[str, object]) -> str:
    if arg.startswith("-") and "=" in arg:
        option, value = arg.split("=", 1)
        return f"{option}={_strip_directories(value, inputs)}"
    if "/" not in arg and os.sep not in arg:
        return arg
    # Only paths lose their directories: a ROS topic such as /robot/pose stays whole.
    is_path = arg in inputs or Path(arg).suffix.lower() in _FILE_SUFFIXES or os.path.exists(arg)
    return (Path(arg).name or arg) if is_path else arg


def make_provenance(
    argv: list[str], parameters: dict, inputs: Mapping[str, bytes | os.PathLike[str]]
) -> dict:
    """The ``provenance`` block of an artefact: tool, command, parameters, input hashes.

    Nothing in it depends on the clock or the machine, so a re-run on the same
    inputs gives the same bytes.

    Parameters
    ----------
    argv : list of str
        The command-line arguments after the program name (``sys.argv[1:]``).
        Arguments that are paths (an input, a known file suffix, or an existing
        path) keep only their basename.
    parameters : dict
        The stage's effective options (a config that re-runs the stage); copied.
    inputs : mapping of str to bytes or PathLike
        Input path as given on the command line -> its content, or the path to
        hash (a file or a recording folder, or ``-`` for what was read from stdin).

    Returns
    -------
    dict
        ``{tool, command, parameters, inputs}`` with ``inputs`` sorted by name.
    """
    names = _display_names(list(inputs))
    hashes = {names[path]: sha256_of(content) for path, content in inputs.items()}
    return {
        "tool": f"handeye {__version__}",
        "command": shlex.join(["handeye", *(_strip_directories(arg, inputs) for arg in argv)]),
        "parameters": copy.deepcopy(parameters),
        "inputs": dict(sorted(hashes.items())),
    }
