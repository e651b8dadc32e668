"""The results store of a sweep: one folder, resumable, readable with plain pandas.

    DIR/manifest.json      what the sweep is (its configuration and hash, design seed, code
                           version); replaced atomically
    DIR/design.parquet     every run of the design with its run_id, written before any run
    DIR/results/*.parquet  one file per finished batch of runs; only complete files ever
                           appear there (written under a dot-temporary name in DIR, then
                           renamed into results/)

``pandas.read_parquet(DIR / "results")`` reads every finished run. A killed process leaves at
most a temporary file behind, which is ignored and cleared on the next open; nothing locks
the folder. Resuming reads the run ids already present and runs only the rest.
"""

import hashlib
import json
import shutil
import time
import uuid
from pathlib import Path

from .. import __version__
from ..errors import InputError
from ..files import atomic_write

MANIFEST = "manifest.json"
DESIGN = "design.parquet"
RESULTS = "results"
FORMAT = 1
#: What a sweep writes beside its results (cleared by --fresh).
OUTPUTS = ("best.json", "refined.json", "table.md", "pareto.csv", "scatter.png", "parameters.png")


def config_hash(identity):
    """SHA-256 of the canonical JSON of a sweep's identity (its configuration)."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def write_json(path, data):
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    atomic_write(path, lambda p: Path(p).write_text(text, encoding="utf-8"))


def read_manifest(out_dir):
    """The manifest of the sweep in ``out_dir``, or None when there is none."""
    path = Path(out_dir) / MANIFEST
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a readable sweep manifest ({exc})") from None
    if (not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("identity"), dict)
            or not isinstance(data.get("runs"), int) or not isinstance(data.get("config_hash"), str)):
        raise InputError(f"{path}: not a sandsteer sweep manifest (format {FORMAT})")
    if config_hash(data["identity"]) != data["config_hash"]:
        raise InputError(f"{path}: its configuration does not match its hash (edited by hand?)")
    return data


def first_difference(a, b, prefix=""):
    """The first key (dotted path) where two identities differ, or None."""
    for key in sorted(set(a) | set(b)):
        if key not in a or key not in b:
            return prefix + key
        va, vb = a[key], b[key]
        if isinstance(va, dict) and isinstance(vb, dict):
            inner = first_difference(va, vb, prefix + key + ".")
            if inner:
                return inner
        elif va != vb:
            return prefix + key
    return None


class SweepStore:
    """A sweep folder opened for writing (:meth:`create` or :meth:`resume`) or reading
    (:meth:`open`)."""

    def __init__(self, out_dir, manifest):
        self.dir = Path(out_dir)
        self.manifest = manifest

    # --- opening -----------------------------------------------------------------------------

    @classmethod
    def open(cls, out_dir):
        """An existing sweep folder, for reading."""
        manifest = read_manifest(out_dir)
        if manifest is None:
            raise InputError(f"{out_dir}: no sweep here (no {MANIFEST})")
        return cls(out_dir, manifest)

    @classmethod
    def create_or_resume(cls, out_dir, identity, design, fresh=False):
        """Open ``out_dir`` for the sweep ``identity`` (a JSON-able dict) with ``design`` (a
        DataFrame with run_id and the parameters). A folder holding the same sweep is resumed;
        one holding a different sweep is refused (``fresh`` clears its results first); a new
        folder gets the manifest and the design before any run starts."""
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: exists and is not a folder")
        # --fresh starts over whatever the folder holds, even a manifest that cannot be read
        existing = read_manifest(out) if out.is_dir() and not fresh else None
        digest = config_hash(identity)
        if existing is not None and not fresh:
            if existing.get("config_hash") != digest:
                key = first_difference(existing["identity"], identity) or "configuration"
                raise InputError(f"--out {out}: holds a different sweep ({key} differs: "
                                 f"{_show(existing['identity'], key)} there, {_show(identity, key)} now); "
                                 "--fresh to start over")
            store = cls(out, existing)
            if (out / RESULTS).exists() and not (out / RESULTS).is_dir():
                raise InputError(f"--out {out}: {RESULTS} is not a folder")
            (out / RESULTS).mkdir(exist_ok=True)
            store._clear_temporaries()
            return store
        if existing is None and out.is_dir() and not fresh and not _only_an_unfinished_start(out):
            raise InputError(f"--out {out}: folder is not empty and holds no sweep (use another folder or --fresh)")
        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / RESULTS).mkdir(exist_ok=True)
        except OSError as exc:
            raise InputError(f"--out {out}: cannot be created ({exc.strerror})") from None
        if fresh:
            for part in (out / RESULTS).glob("*.parquet"):
                part.unlink()
            for name in OUTPUTS:
                (out / name).unlink(missing_ok=True)
            shutil.rmtree(out / "optimum", ignore_errors=True)
        manifest = {
            "format": FORMAT,
            "sandsteer_version": __version__,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "config_hash": digest,
            "identity": identity,
            "runs": len(design),
        }
        store = cls(out, manifest)
        store._clear_temporaries()
        atomic_write(out / DESIGN, lambda p: design.to_parquet(p, index=False))
        write_json(out / MANIFEST, manifest)
        return store

    def _clear_temporaries(self):
        for folder in (self.dir, self.dir / RESULTS):
            for tmp in folder.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    # --- reading -----------------------------------------------------------------------------

    @property
    def identity(self):
        return self.manifest["identity"]

    def design(self):
        import pandas as pd

        return pd.read_parquet(self.dir / DESIGN)

    def parts(self):
        return sorted((self.dir / RESULTS).glob("*.parquet"))

    def results(self):
        """Every finished run, sorted by run_id (an empty frame when none has finished)."""
        import pandas as pd

        parts = self.parts()
        if not parts:
            return pd.DataFrame()
        try:
            frame = pd.read_parquet(self.dir / RESULTS)  # one dataset read (dot-files are skipped)
        except (ValueError, TypeError, OSError):  # parts whose schemas pyarrow will not unify
            frame = pd.concat([_read_part(p) for p in parts], ignore_index=True)
        # a run id is stored once by construction; two sweeps run into one folder at the same
        # time (unsupported) would store some twice: keep the first
        frame = frame.drop_duplicates("run_id", keep="first")
        return frame.sort_values("run_id", kind="stable").reset_index(drop=True)

    def done_ids(self):
        import pyarrow.parquet as pq

        done = set()
        for part in self.parts():
            try:
                done.update(pq.read_table(part, columns=["run_id"]).column("run_id").to_pylist())
            except (ValueError, KeyError, OSError) as exc:
                raise InputError(f"{part}: not a readable results file ({' '.join(str(exc).split())}); "
                                 "remove it and the sweep resumes its runs") from None
        return done

    # --- writing -----------------------------------------------------------------------------

    def write_batch(self, rows):
        """Store finished runs (a list of dicts) as one complete Parquet file."""
        import pandas as pd

        if not rows:
            return None
        frame = pd.DataFrame(rows)
        first = int(frame["run_id"].min())
        path = self.dir / RESULTS / f"part-{first:08d}-{uuid.uuid4().hex[:8]}.parquet"
        # written beside results/, not in it: only complete files ever appear there
        atomic_write(path, lambda p: frame.to_parquet(p, index=False), tmp_dir=self.dir)
        return path

    def write_json(self, name, data):
        write_json(self.dir / name, data)


def _read_part(part):
    import pandas as pd

    try:
        return pd.read_parquet(part)
    except (ValueError, KeyError, OSError) as exc:
        raise InputError(f"{part}: not a readable results file ({' '.join(str(exc).split())}); "
                         "remove it and the sweep resumes its runs") from None


def _only_an_unfinished_start(out):
    """True for a folder that a sweep killed while it was being created left behind (the
    results folder, still empty, the design, temporaries, but no manifest), or an empty one."""
    for entry in out.iterdir():
        if entry.name == RESULTS and entry.is_dir() and not any(entry.glob("*.parquet")):
            continue
        if entry.name == DESIGN or (entry.name.startswith(".") and entry.name.endswith(".tmp")):
            continue
        return False
    return True


def _show(identity, key):
    value = identity
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return "absent"
        value = value[part]
    text = json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."
