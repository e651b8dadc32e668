"""The results store of a sweep: one folder, resumable, readable with plain pandas.

    DIR/manifest.json      what the sweep is (its configuration and hash, design seed, code
                           version) and its design's length ("runs"); replaced atomically
    DIR/design.parquet     every run of the design with its run_id, written before any run
                           (and again, longer, before the runs a grown sweep adds)
    DIR/results/*.parquet  one file per finished batch of runs; only complete files ever
                           appear there (written under a dot-temporary name in DIR, then
                           renamed into results/)
    DIR/results.sha256     the SHA-256 of every part (``sha256sum -c results.sha256`` in DIR),
                           replaced atomically before the part it lists is renamed into place
    DIR/.lock              the advisory lock (flock) of the command using the folder

``pandas.read_parquet(DIR / "results")`` reads every finished run. A killed process leaves at
most a temporary file behind, which is ignored and cleared on the next open, and its lock goes
with it (the kernel releases a dead process's flock). Resuming reads the run ids already
present and runs only the rest. Every read checks each part against its SHA-256; a store
written before the index existed is read unchecked and indexed when it is next resumed.

A sweep's identity leaves out its number of runs: the first N points of its Sobol design are
the same whatever the length drawn, so a sweep opened for more runs than it holds grows (the
longer design and then the manifest's "runs" are written, the stored runs stay valid), and
one opened for fewer is resumed as it is. Manifests written before that hold "samples" in
their identity (and their hash covers it): they are read as they are, compared without it,
and rewritten in the new form only when the sweep grows.
"""

import contextlib
import errno
import fcntl
import hashlib
import io
import json
import os
import shutil
import socket
import time
import uuid
from pathlib import Path

from .. import __version__
from ..errors import InputError, SweepError
from ..files import atomic_write
from ..jsonout import dumps

MANIFEST = "manifest.json"
DESIGN = "design.parquet"
RESULTS = "results"
#: the results parts (each written whole, once, by one batch); nothing else in results/ is read
PART_GLOB = "part-*.parquet"
INDEX = "results.sha256"
LOCK = ".lock"
OPTIMUM = "optimum"
FORMAT = 1
#: What a sweep writes beside its results (cleared by --fresh).
OUTPUTS = ("best.json", "refined.json", "table.md", "pareto.csv", "scatter.png", "parameters.png")
#: What a selection writes into optimum/: the run's files and where they came from.
OPTIMUM_FILES = ("trajectory.parquet", "summary.json", "forces.png", "trajectory.png", "source.json")
#: Where a selection simulates a new optimum before its files replace optimum/'s.
STAGING = ".optimum-new"


def config_hash(identity):
    """SHA-256 of the canonical JSON of a sweep's identity (its configuration)."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def sweep_identity(identity):
    """The part of a manifest's identity that decides the runs: all of it but "samples", the
    design's length, which older manifests kept there (it is the manifest's "runs")."""
    return {key: value for key, value in identity.items() if key != "samples"}


def different_sweep(manifest, identity):
    """The first key (dotted path) where the sweep of ``manifest`` and the sweep ``identity``
    differ, or None when they are the same sweep (whatever their numbers of runs)."""
    held = sweep_identity(manifest["identity"])
    if config_hash(held) == config_hash(identity):
        return None
    return first_difference(held, identity) or "configuration"


def write_json(path, data):
    """Strict JSON (NaN and infinity as null, as every file and --json output of sandsteer)."""
    text = dumps(data, indent=2) + "\n"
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


# --- one command at a time ---------------------------------------------------------------------

# folders this process holds: real path -> [file descriptor, depth]; a lock taken again by the
# same process (run_sweep inside the CLI's command) nests instead of refusing itself
_HELD = {}


@contextlib.contextmanager
def folder_lock(folder, create=False):
    """Hold the advisory lock of ``folder`` (an exclusive flock on ``folder/.lock``) for the
    block; another process holding it is refused in one line (SweepError: exit 1). The kernel
    drops the lock of a process that dies, so a killed command never blocks the next. Nested
    use in one process is free. ``create``: make the folder first; if the block then fails, a
    folder made here that holds nothing but the lock is removed again."""
    folder = Path(folder)
    made = None
    if create and not folder.is_dir():
        if folder.exists():
            raise InputError(f"--out {folder}: exists and is not a folder")
        made = next((p for p in reversed([folder, *folder.parents]) if not p.exists()), folder)
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"--out {folder}: cannot be created ({exc.strerror})") from None
    key = os.path.realpath(folder)
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield
        finally:
            _HELD[key][1] -= 1
        return
    try:
        fd = _acquire(folder)
    except BaseException:
        if made is not None:  # a folder made for a command that could not lock it goes again
            _remove_if_only_locked(folder, made)
        raise
    _HELD[key] = [fd, 1]
    failed = True
    try:
        yield
        failed = False
    finally:
        del _HELD[key]
        if failed and made is not None:
            _remove_if_only_locked(folder, made)
        os.close(fd)  # releases the lock


def _remove_if_only_locked(folder, made):
    """Remove ``folder`` and its parents up to ``made`` (the folders a failed command made), as
    long as they hold nothing but the lock."""
    with contextlib.suppress(OSError):
        if [entry.name for entry in folder.iterdir()] != [LOCK]:
            return
        (folder / LOCK).unlink()
        for path in [folder, *folder.parents]:
            path.rmdir()
            if path == made:
                break


def _acquire(folder):
    path = folder / LOCK
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        raise InputError(f"{folder}: cannot be locked ({exc.strerror})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip()
        os.close(fd)
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise SweepError(f"{folder}: in use by another sandsteer command" + (f" ({holder})" if holder else "")
                             + "; wait for it to end or use another folder") from None
        raise SweepError(f"{folder}: cannot be locked ({exc.strerror})") from None
    # who holds it, for the refusal of the next one: read only while a live process holds the
    # lock, and rewritten by each holder as soon as it holds it
    text = f"pid {os.getpid()} on {socket.gethostname()}, since {time.strftime('%Y-%m-%d %H:%M:%S')}\n"
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, text.encode("utf-8"), 0)
    except BaseException:  # a full disk: the lock goes with the file, not with the process
        os.close(fd)
        raise
    return fd


@contextlib.contextmanager
def sweep_folder(out_dir, fresh=False):
    """Hold ``out_dir`` for a sweep (``optimize``, ``compare``) for the block: a folder that may
    not hold one is refused first, before anything is written to it (see
    :func:`check_sweep_folder`); a new folder is created."""
    check_sweep_folder(out_dir, fresh)
    with folder_lock(out_dir, create=True):
        yield


def check_sweep_folder(out_dir, fresh=False):
    """Refuse (InputError) a folder a sweep may not be written into: a file, or a non-empty
    folder with no sweep manifest (unless all it holds is what a sweep killed while being
    created leaves). ``fresh`` starts over only where a sweep manifest says a sweep lives:
    a manifest that is not a sandsteer sweep's is refused even then. Reads only."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    if not out.is_dir():
        return
    if (out / MANIFEST).exists():
        if fresh and not _is_a_sweep_manifest(out / MANIFEST):
            raise InputError(f"--out {out}: {MANIFEST} is not a sandsteer sweep manifest; --fresh clears "
                             "only a sweep's folder (use another folder)")
        return
    if not _only_an_unfinished_start(out):
        raise InputError(f"--out {out}: folder is not empty and holds no sweep (use another folder)")


def _is_a_sweep_manifest(path):
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    # the hash is not checked: a sweep whose manifest was edited by hand may be started over
    return isinstance(data, dict) and data.get("format") == FORMAT and isinstance(data.get("identity"), dict)


# --- the results index -------------------------------------------------------------------------


def read_index(out_dir):
    """{part file name: SHA-256 hex} from ``DIR/results.sha256``, or None where there is none (a
    store written before the index, read unchecked)."""
    path = Path(out_dir) / INDEX
    try:
        text = path.read_text(encoding="ascii")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a readable checksum index ({exc})") from None
    entries = {}
    for number, line in enumerate(text.splitlines(), 1):
        digest, sep, name = line.partition("  ")
        if not sep or len(digest) != 64 or not name.startswith(RESULTS + "/"):
            raise InputError(f"{path}: line {number} is not '<sha256>  {RESULTS}/<part>' (damaged?)")
        entries[name[len(RESULTS) + 1:]] = digest
    return entries


def _write_index(out_dir, entries):
    text = "".join(f"{digest}  {RESULTS}/{name}\n" for name, digest in sorted(entries.items()))
    atomic_write(Path(out_dir) / INDEX, lambda p: Path(p).write_text(text, encoding="ascii"))


def _digest(data):
    return hashlib.sha256(data).hexdigest()


# --- the store ---------------------------------------------------------------------------------


class SweepStore:
    """A sweep folder opened for writing (:meth:`create_or_resume`) or reading (:meth:`open`)."""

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
        DataFrame with run_id and the parameters). A folder holding the same sweep is resumed,
        and grown to ``design`` where that is longer than its own (the runs stored stay; a
        shorter ``design`` changes nothing); one holding a different sweep is refused
        (``fresh`` removes what a sweep wrote there and starts over; other files stay); a new
        folder gets the manifest, the design and an empty index before any run starts. A folder holding no sweep is refused, ``fresh`` or
        not. The folder is locked while this runs (the caller may hold the lock longer)."""
        out = Path(out_dir)
        with sweep_folder(out, fresh):
            existing = read_manifest(out) if not fresh and (out / MANIFEST).exists() else None
            digest = config_hash(identity)
            if existing is not None:
                key = different_sweep(existing, identity)
                if key is not None:
                    held = sweep_identity(existing["identity"])
                    raise InputError(f"--out {out}: holds a different sweep ({key} differs: "
                                     f"{_show(held, key)} there, {_show(identity, key)} now); "
                                     "--fresh to start over")
                store = cls(out, existing)
                if (out / RESULTS).exists() and not (out / RESULTS).is_dir():
                    raise InputError(f"--out {out}: {RESULTS} is not a folder")
                store._check_design(design)  # before anything is written
                (out / RESULTS).mkdir(exist_ok=True)
                store._clear_temporaries()
                if read_index(out) is None:
                    store._index_old_parts()
                if len(design) > existing["runs"]:
                    store._grow(identity, design)
                return store
            try:
                (out / RESULTS).mkdir(exist_ok=True)
            except OSError as exc:
                raise InputError(f"--out {out}: cannot be created ({exc.strerror})") from None
            if fresh:
                _remove_what_a_sweep_wrote(out)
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
            _write_index(out, {})
            write_json(out / MANIFEST, manifest)
            return store

    def _check_design(self, design):
        """Refuse (InputError) a ``design`` whose points differ from the stored design's where
        both have them: its runs would not be the ones stored (a SciPy that draws another
        Sobol sequence, a design file replaced by hand)."""
        import numpy as np

        path = self.dir / DESIGN
        if not path.exists():
            return  # nothing to hold against it (a grown sweep writes it again)
        try:
            stored = self.design()
        except (OSError, ValueError) as exc:
            raise InputError(f"{path}: not a readable design ({' '.join(str(exc).split())}); "
                             "--fresh to start over") from None
        n = min(len(stored), len(design))
        columns = list(design.columns)
        if list(stored.columns) != columns or not np.array_equal(stored[columns].to_numpy()[:n],
                                                                 design[columns].to_numpy()[:n]):
            raise InputError(f"{path}: its first {n} runs are not the ones this sweep's design draws "
                             "(another SciPy, or edited?); --fresh to start over")

    def _grow(self, identity, design):
        """Extend the sweep to ``design`` (longer than the stored one, its first runs the same):
        the design first, then the manifest, so a kill in between leaves the sweep as it was
        (a design longer than the manifest's runs is read only as far as they go)."""
        atomic_write(self.dir / DESIGN, lambda p: design.to_parquet(p, index=False))
        manifest = {**self.manifest, "config_hash": config_hash(identity), "identity": identity, "runs": len(design)}
        write_json(self.dir / MANIFEST, manifest)
        self.manifest = manifest

    def _clear_temporaries(self):
        for folder in (self.dir, self.dir / RESULTS):
            for tmp in folder.glob(".*.tmp"):
                if tmp.is_file():
                    tmp.unlink(missing_ok=True)

    def _index_old_parts(self):
        """Index the parts of a store written before the index existed (each must read)."""
        entries = {}
        for part in self.parts():
            data = _read_bytes(part)
            _run_ids(part, data)  # refuses a part that is not a readable results file
            entries[part.name] = _digest(data)
        _write_index(self.dir, entries)

    # --- reading -----------------------------------------------------------------------------

    @property
    def identity(self):
        return self.manifest["identity"]

    def design(self):
        """The stored design, run_id and the parameters, as far as the manifest's runs go."""
        import pandas as pd

        return pd.read_parquet(self.dir / DESIGN).head(int(self.manifest["runs"]))

    def parts(self):
        return sorted((self.dir / RESULTS).glob(PART_GLOB))

    def checked_parts(self):
        """Every part as (path, bytes), each checked against the index: a part whose SHA-256
        differs, or that the index does not list, is refused in one line naming it."""
        parts = self.parts()  # listed before the index is read: the index names a part first
        index = read_index(self.dir)
        checked = []
        for part in parts:
            data = _read_bytes(part)
            if index is not None:
                if part.name not in index:
                    raise InputError(f"{part}: not in {INDEX} (not written by this sweep?); "
                                     "remove it and the sweep resumes its runs")
                if _digest(data) != index[part.name]:
                    raise InputError(f"{part}: damaged (its SHA-256 is not the one {INDEX} holds); "
                                     f"remove it and sandsteer optimize --out {self.dir} redoes its runs")
            checked.append((part, data))
        return checked

    def results(self):
        """Every finished run, sorted by run_id (an empty frame when none has finished)."""
        import pandas as pd
        import pyarrow as pa

        tables = [_read_part(part, data) for part, data in self.checked_parts()]  # the bytes checked
        if not tables:
            return pd.DataFrame()
        try:
            frame = pa.concat_tables(tables, promote_options="default").to_pandas()  # as one dataset read
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # parts whose schemas pyarrow will not unify
            frame = pd.concat([t.to_pandas() for t in tables], ignore_index=True)
        # a run id is stored once by construction (one command at a time holds the folder);
        # keep the first should a part have been copied in by hand
        frame = frame.drop_duplicates("run_id", keep="first")
        return frame.sort_values("run_id", kind="stable").reset_index(drop=True)

    def done_ids(self):
        done = set()
        for part, data in self.checked_parts():
            done.update(_run_ids(part, data))
        return done

    # --- writing -----------------------------------------------------------------------------

    def write_batch(self, rows):
        """Store finished runs (a list of dicts) as one complete Parquet file, its SHA-256 in
        the index before the file appears in results/."""
        import pandas as pd

        if not rows:
            return None
        frame = pd.DataFrame(rows)
        first = int(frame["run_id"].min())
        path = self.dir / RESULTS / f"part-{first:08d}-{uuid.uuid4().hex[:8]}.parquet"
        buffer = io.BytesIO()
        frame.to_parquet(buffer, index=False)
        data = buffer.getvalue()
        if read_index(self.dir) is None:
            self._index_old_parts()
        # entries of parts that never appeared (a kill between the two writes) are dropped
        entries = {name: d for name, d in read_index(self.dir).items() if (self.dir / RESULTS / name).exists()}
        entries[path.name] = _digest(data)
        _write_index(self.dir, entries)
        # written beside results/, not in it: only complete files ever appear there
        atomic_write(path, lambda p: Path(p).write_bytes(data), tmp_dir=self.dir)
        return path

    def write_json(self, name, data):
        write_json(self.dir / name, data)


def _read_bytes(part):
    try:
        return part.read_bytes()
    except OSError as exc:  # an unreadable part is bad input (exit 2), not a refused write
        raise InputError(f"{part}: cannot be read ({exc.strerror})") from None


def _read_part(part, data):
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(pa.BufferReader(data))
    except (ValueError, KeyError, OSError) as exc:
        raise InputError(f"{part}: not a readable results file ({' '.join(str(exc).split())}); "
                         "remove it and the sweep resumes its runs") from None


def _run_ids(part, data):
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(pa.BufferReader(data), columns=["run_id"]).column("run_id").to_pylist()
    except (ValueError, KeyError, OSError) as exc:
        raise InputError(f"{part}: not a readable results file ({' '.join(str(exc).split())}); "
                         "remove it and the sweep resumes its runs") from None


def _remove_what_a_sweep_wrote(out):
    """--fresh: the results parts, their index, the selection's files and optimum/'s files; the
    old manifest goes first, so that a kill midway leaves an unfinished start, not a sweep
    whose results are half gone. Anything else in the folder stays."""
    (out / MANIFEST).unlink(missing_ok=True)
    for part in (out / RESULTS).glob(PART_GLOB):
        part.unlink()
    for name in (INDEX, DESIGN, *OUTPUTS):
        (out / name).unlink(missing_ok=True)
    remove_optimum(out)
    shutil.rmtree(out / STAGING, ignore_errors=True)


def remove_optimum(out):
    """Remove the files a selection wrote into ``out/optimum`` (and the folder, once empty)."""
    folder = Path(out) / OPTIMUM
    for name in OPTIMUM_FILES:
        with contextlib.suppress(FileNotFoundError, NotADirectoryError):
            (folder / name).unlink()
    with contextlib.suppress(OSError):
        folder.rmdir()


def _only_an_unfinished_start(out):
    """True for a folder that a sweep killed while it was being created left behind (the
    results folder, still empty, the design, an index, temporaries, but no manifest), or an
    empty one."""
    for entry in out.iterdir():
        if entry.name == RESULTS and entry.is_dir() and not any(entry.glob("*.parquet")):
            continue
        if entry.name in (DESIGN, INDEX, LOCK) or (entry.name.startswith(".") and entry.name.endswith(".tmp")):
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
