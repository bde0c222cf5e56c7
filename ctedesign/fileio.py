"""File output that is either written whole or not at all, the rule that no output replaces an
input or another output, and input files read only when regular and bounded."""

import errno
import glob
import hashlib
import os
import stat
import tempfile
import time
from pathlib import Path

from .errors import StudyError

#: a temporary file of ours (``.NAME.*.part``) older than this (s) was left by a killed run
STALE_TEMPORARY_AGE_S = 60.0
#: longest file name (bytes) of the file systems written to (ext4, XFS, tmpfs, NTFS)
MAX_NAME_BYTES = 255
#: a target name longer than this gets a temporary file named by its hash: ``.NAME.XXXXXXXX.part``
#: adds 15 bytes, which must stay within MAX_NAME_BYTES
_LONGEST_NAME_IN_TEMPORARY = MAX_NAME_BYTES - 16


class OutputPathError(StudyError):
    """An output path that may not be written: it would replace an input or another output, it is a
    folder or a dangling symlink, its folder is missing, or its name holds control characters."""


def read_regular_file(path: str | Path, max_bytes: int, what: str, hint: str) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``max_bytes``: a FIFO, a device such as
    /dev/zero and a folder are refused before any read. Errors name the file, ``what`` it is (e.g.
    'a study') and for a non-regular file the ``hint`` (e.g. 'a study is a TOML text file')."""
    path = Path(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise StudyError(f"{path}: not a regular file ({hint})")
        if info.st_size > max_bytes:
            raise StudyError(f"{path}: {info.st_size} bytes, larger than {what} may be ({max_bytes} bytes)")
        with open(path, "rb") as handle:
            raw = handle.read(max_bytes + 1)
    except OSError as error:
        raise StudyError(f"{path}: cannot read {what.removeprefix('a ')} file ({error.strerror or error})") from None
    if len(raw) > max_bytes:  # grew while read
        raise StudyError(f"{path}: larger than {what} may be ({max_bytes} bytes)")
    return raw


def check_output_paths(outputs, inputs=(), new_folders=()):
    """Refuse (:class:`OutputPathError`, naming the option) before any work: an output whose name holds a
    control character or is longer than MAX_NAME_BYTES, a dangling symlink, an existing folder, a
    missing folder, and an output that resolves (after symlinks, or as the same file by hard link) to
    an input or to another output. ``outputs`` and ``inputs`` are ``(label, path)`` pairs; a None
    path is skipped and '-' is stdout. ``new_folders`` are folders the command creates (their
    parent checked by the caller): outputs in them need no existing folder."""
    new_folders = {os.path.realpath(folder) for folder in new_folders}
    seen = {}
    for label, path in inputs:
        if path is not None and path != "-":
            for key in _identities(path):
                seen.setdefault(key, (label, True))
    for label, path in outputs:
        if path is None or path == "-":
            continue
        text = os.fspath(path)
        if any(ord(c) < 32 or ord(c) == 127 for c in text):
            raise OutputPathError(f"{label}: {text!r} holds a control character; give a plain file name")
        if len(os.fsencode(os.path.basename(text))) > MAX_NAME_BYTES:
            raise OutputPathError(f"{label}: the file name is longer than {MAX_NAME_BYTES} bytes")
        if os.path.islink(text) and not os.path.exists(text):
            raise OutputPathError(f"{label}: {text} is a dangling symlink (to {os.readlink(text)}); "
                                  "remove it or name another file")
        if os.path.isdir(text):
            raise OutputPathError(f"{label}: {text} is a folder; name a file")
        folder = Path(os.path.realpath(text)).parent
        if not folder.is_dir() and str(folder) not in new_folders:
            raise OutputPathError(f"{label}: cannot write {text}: no such folder {folder}")
        for key in _identities(text):
            if key in seen:
                other, is_input = seen[key]
                if is_input:
                    raise OutputPathError(f"{label} would replace the input {other} ({text}); name another file")
                raise OutputPathError(f"{other} and {label} name the same file {text}")
        for key in _identities(text):
            seen[key] = (label, False)


def _identities(path) -> list:
    """Keys under which two paths are the same file: the resolved path, and (device, inode) if it exists."""
    keys = [os.path.realpath(path)]
    try:
        info = os.stat(path)
        keys.append((info.st_dev, info.st_ino))
    except OSError:
        pass
    return keys


def _temporary_prefix(path: Path) -> str:
    """Prefix of the temporary files of ``path``: its name, or for a long name its hash (the
    temporary name must not pass MAX_NAME_BYTES where the target's own name does not)."""
    name = path.name
    if len(os.fsencode(name)) > _LONGEST_NAME_IN_TEMPORARY:
        name = "ctedesign-" + hashlib.sha256(os.fsencode(name)).hexdigest()[:32]
    return f".{name}."


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path``: through a synced temporary file in the same folder, renamed over
    the target (which keeps its permissions). A symlink is followed to its target; a path that is
    not a regular file (a pipe, a device such as /dev/stdout) is written to directly."""
    return write_atomic_many([(path, data)])[0]


def write_atomic_many(files) -> list[Path]:
    """Write every ``(path, data)`` of ``files`` as :func:`write_atomic` does, all temporary files
    first and then every rename together, so that a failure or a kill before the renames leaves
    every target as it was. Stale temporary files of a target (a killed earlier run) are removed."""
    staged, current = [], None
    try:
        for current, data in files:
            staged.append(_stage(Path(current), data))
        for current, temporary, data in staged:
            if temporary is None:
                _write(current, data)
            else:
                os.replace(temporary, current)
    except BaseException as error:
        for _, temporary, _ in staged:
            if temporary is not None:
                Path(temporary).unlink(missing_ok=True)
        if isinstance(error, OSError):  # name the target, not its temporary file
            raise OSError(error.errno, error.strerror or str(error), str(current)) from error
        raise
    return [target for target, _, _ in staged]


def _mode(data: str | bytes) -> dict:
    return {"mode": "wb"} if isinstance(data, bytes) else {"mode": "w", "encoding": "utf-8"}


def _write(path: Path, data: str | bytes):
    with open(path, **_mode(data)) as out:
        out.write(data)


def _stage(path: Path, data: str | bytes) -> tuple[Path, str | None, str | bytes]:
    """(target, synced temporary file holding ``data`` or None for a non-regular target, data)."""
    if path.is_symlink() and not path.exists():
        raise FileNotFoundError(errno.ENOENT, "a dangling symlink (its target is not created)", str(path))
    existing = path.stat() if path.exists() else None  # follows symlinks
    if existing is not None and not stat.S_ISREG(existing.st_mode):
        return path, None, data
    path = Path(os.path.realpath(path))
    remove_stale_temporaries(path)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=_temporary_prefix(path), suffix=".part")
    try:
        with os.fdopen(handle, **_mode(data)) as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        if existing is not None:
            permissions = stat.S_IMODE(existing.st_mode)
        else:
            umask = os.umask(0)
            os.umask(umask)
            permissions = 0o666 & ~umask
        os.chmod(temporary, permissions)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path, temporary, data


def remove_stale_temporaries(path: Path):
    """Delete ``.NAME.*.part`` beside ``path`` older than STALE_TEMPORARY_AGE_S (left by a kill)."""
    now = time.time()
    for temporary in path.parent.glob(f"{glob.escape(_temporary_prefix(path))}*.part"):
        try:
            if now - temporary.lstat().st_mtime > STALE_TEMPORARY_AGE_S and temporary.is_file():
                temporary.unlink()
        except OSError:
            pass  # gone already, or not ours to remove

