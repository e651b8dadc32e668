"""Files of one simulation: trajectory.parquet, summary.json, forces.png, trajectory.png.

Every file is written to a temporary name in the output folder, and the four are renamed into
place together once all are written, so a reader never sees a half-written file or run.

summary.json is the run's summary plus, where the caller gives it (``simulate --out``), what the
run was made of: the rover and the medium as resolved TOML, the force model and the code
version, recorded the way a sweep manifest records them (``SweepConfig.identity``).
"""

import itertools
import json
import os
from pathlib import Path

from ..errors import InputError
from ..files import atomic_writes
from ..jsonout import dumps
from ..task import error_along_path_m

FILES = ("trajectory.parquet", "summary.json", "forces.png", "trajectory.png")


def prepare_out_dir(out_dir):
    """Create ``out_dir`` (refusing a path that is a file) before any work starts."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out}: cannot be created ({exc.strerror})") from None
    return out


def check_out_dir(out_dir):
    """Refuse an ``--out`` that cannot become a folder of results, before any work and without
    creating it: the folder is made only when its files are written, so a run that fails leaves
    no empty folder behind (and an existing one as it was)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"--out {out}: cannot be created ({parent} is not a folder)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"--out {out}: cannot be written ({parent} is not writable)")
    return out


def check_run_out_dir(out_dir):
    """:func:`check_out_dir` for ``simulate``, which also refuses a folder that is neither empty
    nor an earlier simulate output (told by its summary.json): its files would be overwritten
    (a folder such as / or a home folder)."""
    out = check_out_dir(out_dir)
    if out.is_dir() and next(out.iterdir(), None) is not None and not _holds_a_run(out):
        raise InputError(f"--out {out}: holds files that are not a simulate output (give a new or empty folder, "
                         "or one that an earlier simulate wrote)")
    return out


def _holds_a_run(out):
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(summary, dict) and {"steps", "sim_time_s", "status"} <= set(summary)


def provenance(rover, medium, model, controller="none"):
    """What a run was made of, as summary.json records it: ``rover_toml`` and ``medium_toml``
    (resolved TOML, as in a sweep manifest: the [controller] gains only when ``controller`` is
    not "none"), ``model`` and ``code_version``."""
    from .. import __version__

    return {"rover_toml": rover.to_toml(controller=controller != "none"), "medium_toml": medium.to_toml(), "model": model,
            "code_version": __version__}


def write_run(result, task, out_dir, extra=None):
    """Write the four files of ``result`` into ``out_dir`` (created if needed); ``extra`` (a
    dict, e.g. :func:`provenance`) is added to summary.json. All four files are written or none,
    and a folder made for them is removed again when they cannot be."""
    out = Path(out_dir)
    new = list(itertools.takewhile(lambda f: not f.exists(), (out, *out.parents)))  # innermost first
    prepare_out_dir(out)
    try:
        _write_run(result, task, out, extra)
    except BaseException:
        for folder in new:  # the folders made for this run go with it (those left empty)
            try:
                folder.rmdir()
            except OSError:
                break
        raise
    return [out / name for name in FILES]


def _write_run(result, task, out, extra):
    import pandas as pd

    from ..plots import force_figure, trajectory_figure

    frame = pd.DataFrame(result.trajectory)
    text = dumps({**result.summary, **(extra or {})}, indent=2) + "\n"
    fig = force_figure(result.trajectory, task)
    xy = frame[["x_m", "y_m"]].to_numpy()
    fig2 = trajectory_figure(result.trajectory, task, error_along_path_m(task, xy))
    # all four or none: a disk that fills up at the figures leaves no run without them
    atomic_writes([(out / "trajectory.parquet", lambda p: frame.to_parquet(p, index=False)),
                   (out / "summary.json", lambda p: Path(p).write_text(text, encoding="utf-8")),
                   (out / "forces.png", lambda p: fig.savefig(p, format="png", dpi=110)),
                   (out / "trajectory.png", lambda p: fig2.savefig(p, format="png", dpi=110))])
