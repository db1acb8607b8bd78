"""Result files: written atomically (to a temporary name, then renamed), read back safely."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

_TMP = ".tmp"  # an atomic write's temporary file is ".NAME.RANDOM.tmp" beside NAME


def _file_mode() -> int:
    """The mode a new file gets from the process's umask (0o644 under umask 022).

    mkstemp creates its file 0o600 whatever the umask; a result file must get what a plain
    ``open(path, "w")`` would give. The umask can only be read by setting it, so it is set back
    at once (nothing else in mofql changes it).
    """
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def remove_stale_temporaries(path: str | Path) -> None:
    """Remove what killed atomic writes of ``path`` left beside it (never ``path`` itself)."""
    target = Path(path)
    for stale in target.parent.glob(f".{target.name}.*{_TMP}"):
        stale.unlink(missing_ok=True)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one."""
    target = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=_TMP)
    except OSError as exc:
        raise _naming(exc, target) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), _file_mode())
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise _naming(exc, target) from None
        raise
    return target


def _naming(exc: OSError, target: Path) -> OSError:
    """The error of a failed write, naming the file meant (not its temporary name; a failed
    write or fsync names no file at all)."""
    return type(exc)(exc.errno, exc.strerror or str(exc), str(target))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write_bytes` for UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, data: Any) -> Path:
    return atomic_write_text(path, json.dumps(data, indent=2, allow_nan=True) + "\n")


def write_csv(path: str | Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> Path:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k, "") for k in columns})
    return atomic_write_text(path, buf.getvalue())


def read_json(path: str | Path) -> Any:
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p} does not exist")
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p} is not valid JSON ({exc})") from None
