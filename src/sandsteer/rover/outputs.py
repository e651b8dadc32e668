"""Files of one simulation: trajectory.parquet, summary.json, forces.png, trajectory.png.

Every file is written to a temporary name in the output folder and renamed into place, so a
reader never sees a half-written file.

summary.json is the run's summary plus, where the caller gives it (``simulate --out``), what the
run was made of: the rover and the medium as resolved TOML, the force model and the code
version, recorded the way a sweep manifest records them (``SweepConfig.identity``).
"""

import json
from pathlib import Path

from ..errors import InputError
from ..files import atomic_write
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


def check_run_out_dir(out_dir):
    """Refuse, before any work, an ``--out`` of ``simulate`` that is not a new or empty folder
    or one that holds an earlier simulate output (told by its summary.json): its files would
    be overwritten (a folder such as / or a home folder)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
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


def provenance(rover, medium, model):
    """What a run was made of, as summary.json records it: ``rover_toml`` and ``medium_toml``
    (resolved TOML, as in a sweep manifest), ``model`` and ``code_version``."""
    from .. import __version__

    return {"rover_toml": rover.to_toml(), "medium_toml": medium.to_toml(), "model": model,
            "code_version": __version__}


def write_run(result, task, out_dir, extra=None):
    """Write the four files of ``result`` into ``out_dir`` (created if needed); ``extra`` (a
    dict, e.g. :func:`provenance`) is added to summary.json."""
    import pandas as pd

    from ..plots import force_figure, trajectory_figure

    out = prepare_out_dir(out_dir)
    frame = pd.DataFrame(result.trajectory)
    atomic_write(out / "trajectory.parquet", lambda p: frame.to_parquet(p, index=False))
    text = dumps({**result.summary, **(extra or {})}, indent=2) + "\n"
    atomic_write(out / "summary.json", lambda p: Path(p).write_text(text, encoding="utf-8"))
    fig = force_figure(result.trajectory, task)
    atomic_write(out / "forces.png", lambda p: fig.savefig(p, format="png", dpi=110))
    xy = frame[["x_m", "y_m"]].to_numpy()
    fig2 = trajectory_figure(result.trajectory, task, error_along_path_m(task, xy))
    atomic_write(out / "trajectory.png", lambda p: fig2.savefig(p, format="png", dpi=110))
    import matplotlib.pyplot as plt

    plt.close(fig)
    plt.close(fig2)
    return [out / name for name in FILES]
