"""Reading the TOML files users write (media, rovers): one place for the errors they get."""

import tomllib
from pathlib import Path

from .errors import InputError


def read_toml(path, label):
    """The mapping in the TOML file ``path``; ``label`` ('medium file', 'rover file') starts
    every error message, which also names the file."""
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))  # TOML is UTF-8 by definition
    except FileNotFoundError:
        raise InputError(f"{label} {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{label} {path}: cannot be read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{label} {path}: not valid TOML ({exc})") from None
