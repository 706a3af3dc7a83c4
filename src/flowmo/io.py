"""Atomic outputs: a killed job leaves a temporary name behind, never a half-file under the final name."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path


def _umask() -> int:
    """This process's umask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode(directory: bool = False) -> int:
    """The mode the umask gives a new file (0644 under the usual 022) or folder (0755): a temporary file from
    ``mkstemp`` is 0600 and ``mkdtemp``'s folder 0700 whatever the umask, so an output renamed from one would be
    private to its owner (unreadable to a group sharing the project on a cluster, or to a web server)."""
    return (0o777 if directory else 0o666) & ~_umask()


@contextlib.contextmanager
def atomic_dir(path):
    """Yield a temporary directory beside ``path``; on success it replaces ``path`` whole."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=path.parent))
    os.chmod(tmp, new_file_mode(directory=True))
    try:
        yield tmp
        for f in tmp.iterdir():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        if path.exists():
            shutil.rmtree(path) if path.is_dir() else path.unlink()
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, new_file_mode())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def npz_bytes(arrays: dict) -> bytes:
    """A compressed ``.npz`` of ``arrays`` with fixed member timestamps: the same arrays give the same bytes.

    (``np.savez`` stamps each member with the current time.)
    """
    import io
    import zipfile

    import numpy as np

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, member.getvalue(), compresslevel=6)
    return buf.getvalue()


def write_csv(path, header, rows) -> str:
    """Write a CSV (``header`` then ``rows``, ``\\n`` line ends, minimal quoting) atomically; return its text.

    The one CSV writer of every results file.
    """
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    text = buf.getvalue()
    atomic_write_text(path, text)
    return text


def read_csv_rows(path, error: type[Exception]) -> tuple[list, list[dict]]:
    """The header and the rows (dicts by column) of the CSV ``path``; blank lines skipped, a row whose field count
    is not the header's refused with ``error`` naming the file and row. The one CSV reader of the results files'
    readers (``flowmo.plan.cell.read_cells``, ``flowmo.figures.common.read_csv``), which check the columns."""
    import csv

    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None) or []
        lines = [r for r in reader if r]
    ragged = next((i for i, r in enumerate(lines, 1) if len(r) != len(header)), None)
    if ragged is not None:
        raise error(f"{path}: row {ragged} has {len(lines[ragged - 1])} fields, not {len(header)}")
    return header, [dict(zip(header, r)) for r in lines]
