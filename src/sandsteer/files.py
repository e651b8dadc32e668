"""Writing files so that a reader never sees a half-written one."""

import os
import tempfile
from pathlib import Path


def atomic_write(path, write, tmp_dir=None):
    """Call ``write(tmp_path)`` on a temporary file (a dot-name ending in .tmp, beside ``path``
    or in ``tmp_dir`` on the same file system) and rename it into place; on any failure the
    temporary file is removed."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=tmp_dir or path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())  # the data is on disk before the name says it is complete
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
