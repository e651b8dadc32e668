"""Reading the TOML files users write (media, rovers): one place for the errors they get."""

import tomllib
from pathlib import Path

from .errors import InputError
from .limits import check_file_size


def read_toml(path, label):
    """The mapping in the TOML file ``path``; ``label`` ('medium file', 'rover file') starts
    every error message, which also names the file. A file above the TOML size cap
    (``limits.FILE_SIZE_LIMITS``) is refused before it is read."""
    if Path(path).is_dir():
        raise InputError(f"{label} {path}: is a folder, not a file")
    check_file_size(path, "toml", label)
    try:
        text = Path(path).read_text(encoding="utf-8")  # TOML is UTF-8 by definition
    except FileNotFoundError:
        raise InputError(f"{label} {path}: no such file") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:  # ValueError: a NUL in the path
        raise InputError(f"{label} {path}: cannot be read ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{label} {path}: not valid TOML ({exc})") from None
