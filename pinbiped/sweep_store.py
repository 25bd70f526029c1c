"""Sweep results on disk: a folder that is a Parquet dataset as it stands.

    OUT/_sweep.json            the spec, its digest and pinbiped's version (readers skip "_" names)
    OUT/_common_metadata       the schema (Parquet convention)
    OUT/_lock                  held by the one process writing the folder
    OUT/part-NNNNNN.parquet    one per finished chunk, every part with the same schema

A part is written to a temporary file of its own (``.part-NNNNNN.parquet.<random>.tmp``, hidden
from readers: ``atomic.write_atomically``) and renamed, so two writers of one chunk never collide and a reader sees a whole
part or none. Folders written by pinbiped 0.1.0 (``sweep.json`` beside the parts, column types
inferred per part) are read, and upgraded to this layout when resumed.
"""

from __future__ import annotations

import json
import os
import socket
from dataclasses import asdict
from pathlib import Path

from . import validate
from .atomic import write_atomically
from .errors import PinbipedError
from .sweep_spec import SweepSpec

META = "_sweep.json"
LEGACY_META = "sweep.json"  # pinbiped 0.1.0
LOCK = "_lock"
COMMON = "_common_metadata"
OWN_FILES = {META, LOCK, COMMON}  # a folder holding only these holds no results yet

COLUMNS = {  # name -> pyarrow type name; the swept axes follow as float64 columns "p:<axis>"
    "point": "int64",
    "chunk": "int64",
    "status": "string",
    "reason": "string",
    "walked": "bool",
    "steps_done": "int64",
    "stable": "bool",
    "max_abs_multiplier": "float64",
    "period": "float64",
    "step_length": "float64",
    "speed": "float64",
    "specific_resistance": "float64",
}
NUMERIC = ("period", "step_length", "speed", "specific_resistance", "max_abs_multiplier", "steps_done")  # plottable


def schema(axes, metadata: dict | None = None):
    """The one schema of every part of a sweep over ``axes`` (names)."""
    import pyarrow as pa

    fields = [pa.field(k, pa.type_for_alias(t)) for k, t in COLUMNS.items()]
    fields += [pa.field(f"p:{k}", pa.float64()) for k in sorted(axes)]
    return pa.schema(fields, metadata=metadata)


def _part_metadata(spec: SweepSpec) -> dict:
    from . import __version__

    return {"pinbiped.sweep": json.dumps(asdict(spec), default=str), "pinbiped.version": __version__, "pinbiped.digest": spec.digest()}


def part_path(out: Path, chunk_id: int) -> Path:
    return Path(out) / f"part-{chunk_id:06d}.parquet"


def parquet_bytes(table, **options) -> bytes:
    """``table`` as a Parquet file's bytes (``options``: ``pyarrow.parquet.write_table``'s). Written
    to memory, not into the target's file: a Ctrl-C inside pyarrow's writer leaves it open, and its
    finaliser then writes to that file after it was closed ("Exception ignored in
    ParquetWriter.__del__ ... write to closed file" under the interrupted line, a sweep storm found);
    in memory that late close writes to a buffer nobody reads."""
    import io

    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(table, buf, **options)
    return buf.getvalue()


def write_part(out, spec: SweepSpec, chunk_id: int, rows: list[dict]) -> Path:
    """Write one finished chunk (the sweep's schema whatever the rows hold)."""
    import pyarrow as pa

    table = pa.Table.from_pylist(rows, schema=schema(spec.axes, _part_metadata(spec)))
    final = part_path(out, chunk_id)
    data = parquet_bytes(table, write_page_checksum=True)  # CRCs: a flipped bit is found on resume
    write_atomically(final, lambda f: f.write(data))
    return final


def part_problem(path: Path, spec: SweepSpec, chunk_id: int) -> str | None:
    """Why the part of ``chunk_id`` is not a finished part of ``spec`` (None when it is): unreadable
    (footer, pages or columns), another spec's digest, or not exactly the chunk's points."""
    import pyarrow.parquet as pq

    try:
        f = pq.ParquetFile(path, page_checksum_verification=True)
        meta = f.schema_arrow.metadata or {}
        table = f.read()
        target = schema(spec.axes)
        table.select(target.names).cast(target)  # every column there, of the sweep's types (0.1.0's null columns cast)
    except Exception as exc:  # noqa: BLE001 - any damage (a flipped byte can break even a column name's UTF-8) is "unreadable"
        return f"unreadable ({_why(exc)})"
    digest = meta.get(b"pinbiped.digest", b"").decode(errors="replace")
    if digest != spec.digest():
        return f"written by another sweep (digest {digest or 'none'} != {spec.digest()})"
    first = chunk_id * spec.chunk
    if table.column("point").to_pylist() != list(range(first, first + spec.chunk_size(chunk_id))):
        return f"holds {table.num_rows} rows, not points {first}..{first + spec.chunk_size(chunk_id) - 1}"
    return None


def _why(exc: Exception) -> str:
    first = str(exc).splitlines()[:1]
    return f"{type(exc).__name__}: {first[0][:120] if first else ''}"


def remove_stale_temporaries(out: Path) -> list[Path]:
    """The hidden temporary parts a killed writer left (``.part-*.tmp``), removed: the caller holds
    the folder's lock, so no writer is alive to finish them."""
    stale = [p for p in Path(out).glob(".part-*.tmp") if p.is_file() or p.is_symlink()]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


def part_ids(out: Path) -> list[int]:
    ids = []
    for p in Path(out).glob("part-*.parquet"):
        tail = p.stem.split("-", 1)[1]
        if tail.isdigit():
            ids.append(int(tail))
    return sorted(ids)


# ---------------------------------------------------------------------- metadata
def read_meta(out: Path) -> dict:
    """The folder's metadata (``_sweep.json``, or 0.1.0's ``sweep.json``), checked."""
    out = Path(out)
    path = out / META if (out / META).exists() else out / LEGACY_META
    if not path.exists():
        raise PinbipedError(f"{out} is not a pinbiped sweep result (no {META})")
    from .input_files import read_bytes

    data = read_bytes(path, "sweep metadata", "a JSON file")  # a pipe or a folder in its place: refused, never opened
    try:
        meta = json.loads(data.decode("utf-8"))
        if not (isinstance(meta, dict) and isinstance(meta["spec"], dict) and isinstance(meta["spec"]["axes"], dict)):
            raise ValueError("no spec with axes")
        str(meta["digest"])
    except (ValueError, KeyError, TypeError, RecursionError) as exc:
        raise PinbipedError(f"{path} is corrupt ({type(exc).__name__}: {str(exc)[:100]}); remove the folder or restore the file") from None
    return meta


def write_meta(out: Path, spec: SweepSpec) -> None:
    """``_sweep.json`` and ``_common_metadata``; a 0.1.0 ``sweep.json`` is replaced."""
    import pyarrow.parquet as pq

    from . import __version__

    out = Path(out)
    meta = {"spec": asdict(spec), "digest": spec.digest(), "pinbiped_version": __version__}
    text = json.dumps(meta, indent=1, default=str, allow_nan=False).encode()
    write_atomically(out / META, lambda f: f.write(text))
    write_atomically(out / COMMON, lambda f: pq.write_metadata(schema(spec.axes, _part_metadata(spec)), f))
    (out / LEGACY_META).unlink(missing_ok=True)


# ---------------------------------------------------------------------- one writer per folder
class FolderLock:
    """``OUT/_lock`` created exclusively (pid and host inside); a lock left by a dead process on
    this host is taken over, any other is refused with a message."""

    def __init__(self, out: Path):
        self.path = Path(out) / LOCK
        self.owned = False

    def __enter__(self) -> FolderLock:
        me = f"{os.getpid()} {socket.gethostname()}"
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self.path.read_text(errors="replace").split() if self.path.exists() else []
                if len(holder) == 2 and holder[1] == socket.gethostname() and holder[0].isdigit() and not _alive(int(holder[0])):
                    self.path.unlink(missing_ok=True)  # stale: its writer is gone
                    continue
                who = f"process {holder[0]} on {holder[1]}" if len(holder) == 2 else "another process"
                raise PinbipedError(
                    f"{self.path.parent} is being written by {who}; wait for it, or remove {self.path} if that run is gone"
                ) from None
            with os.fdopen(fd, "w") as f:
                f.write(me)
            self.owned = True
            return self
        raise PinbipedError(f"cannot lock {self.path.parent}")

    def __exit__(self, *exc) -> None:
        if self.owned:
            self.path.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie is gone too
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True


# ---------------------------------------------------------------------- reading
@validate.checked(out=validate.path)
def load_results(out):
    """Every finished row of a sweep result folder as one ``pyarrow.Table`` with the sweep's schema,
    sorted by point (``.to_pandas()`` for a DataFrame). Reads 0.1.0 folders too."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    if not out.is_dir():
        raise PinbipedError(f"sweep result folder not found: {out}")
    meta = read_meta(out)
    target = schema(meta["spec"]["axes"])
    tables = []
    for cid in part_ids(out):
        path = part_path(out, cid)
        try:
            if not path.is_file():
                raise ValueError("not a regular file")
            t = pq.ParquetFile(path, page_checksum_verification=True).read()  # a flipped bit is refused, not read
            t = t.select(target.names).cast(target)
        except Exception as exc:  # noqa: BLE001 - any damage to a part is reported the same way
            raise PinbipedError(f"{path} is not a readable part ({_why(exc)}); rerun with --resume to redo it") from None
        tables.append(t)
    table = pa.concat_tables(tables) if tables else target.empty_table()
    table = table.sort_by("point").replace_schema_metadata({"pinbiped.sweep": json.dumps(meta["spec"]), "pinbiped.digest": meta["digest"]})
    return table
