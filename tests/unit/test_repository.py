"""The checkout itself: the folders the README's commands write into are ignored by git, so
running the documented commands in a checkout leaves ``git status`` clean."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_output_folders_of_the_readme_commands_are_ignored():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    folders = {m.split("/")[0] for m in re.findall(r"--out ([A-Za-z0-9_][\w./-]*)", readme)} - {"DIR", "OUT"}
    assert {"sweeps", "runs", "study"} <= folders  # the README's own examples
    patterns = {line.strip() for line in (ROOT / ".gitignore").read_text(encoding="utf-8").splitlines()}
    missing = sorted(f for f in folders if not {f"/{f}/", f"{f}/", f"/{f}", f} & patterns)
    assert not missing, f"README writes into {missing}, which .gitignore does not ignore"
