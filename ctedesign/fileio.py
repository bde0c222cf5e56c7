"""File output that is either written whole or not at all."""

import os
import stat
import tempfile
from pathlib import Path


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path``: through a synced temporary file in the same folder, renamed over
    the target (which keeps its permissions). A symlink is followed to its target; a path that is
    not a regular file (a pipe, a device such as /dev/stdout) is written to directly."""
    path = Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    encoding = {} if isinstance(data, bytes) else {"encoding": "utf-8"}
    existing = path.stat() if path.exists() else None  # follows symlinks
    if existing is not None and not stat.S_ISREG(existing.st_mode):
        with open(path, mode, **encoding) as out:
            out.write(data)
        return path
    path = Path(os.path.realpath(path))
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(handle, mode, **encoding) as out:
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
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path
