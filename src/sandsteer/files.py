"""Writing files so that a reader never sees a half-written one."""

import os
import tempfile
from pathlib import Path


def atomic_write(path, write, tmp_dir=None):
    """Call ``write(tmp_path)`` on a temporary file (a dot-name ending in .tmp, beside ``path``
    or in ``tmp_dir`` on the same file system) and rename it into place; on any failure the
    temporary file is removed."""
    atomic_writes([(path, write)], tmp_dir)


def atomic_writes(writes, tmp_dir=None):
    """Write every ``(path, write)`` of ``writes`` as :func:`atomic_write` does, but rename them
    into place only once all are written: on any failure (a full disk) none is, and every
    temporary file is removed. An OSError that names no file (a full disk met by pyarrow or
    Matplotlib) is given the path being written, for its one-line message."""
    done = []
    try:
        for path, write in writes:
            path = Path(path)
            try:
                fd, tmp = tempfile.mkstemp(dir=tmp_dir or path.parent, prefix=f".{path.name}.", suffix=".tmp")
                os.close(fd)
                done.append((tmp, path))
                write(tmp)
                with open(tmp, "rb+") as f:
                    os.fsync(f.fileno())  # the data is on disk before the name says it is complete
            except OSError as exc:
                if exc.filename is None or os.path.basename(str(exc.filename)).startswith(f".{path.name}."):
                    exc.filename = str(path)  # the temporary name means nothing to a user
                raise
            os.chmod(tmp, 0o644)
        for tmp, path in done:
            os.replace(tmp, path)  # a rename needs no space: once here, every file gets its name
    except BaseException:
        for tmp, _ in done:
            Path(tmp).unlink(missing_ok=True)
        raise
