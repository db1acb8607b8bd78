"""Result files: written atomically (to a temporary name, then renamed), read back safely."""

from __future__ import annotations

import csv
import io
import json
import os
import socket
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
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


#: The lock file a command holds in the folder it writes (:func:`folder_lock`).
LOCK_NAME = ".mofql-lock"


class FolderBusyError(ValueError):
    """Another process holds the folder's lock: the folder is being written."""


def _try_lock(fd: int) -> bool:
    # An advisory lock of the whole file, released by the OS when the holder exits, however
    # it exits (kill -9 included): a lock file left behind by a killed command is free.
    if sys.platform == "win32":
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _owner_text(path: Path) -> str:
    try:
        owner = json.loads(path.read_text())
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(float(owner["started"])))
        return (f"'{owner['command']}' (pid {owner['pid']} on {owner['host']}, started "
                f"{started})")  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError):
        return "another mofql command"


def holds_files(folder: str | Path) -> bool:
    """Whether ``folder`` holds anything besides its lock file."""
    return any(p.name != LOCK_NAME for p in Path(folder).iterdir())


@contextmanager
def folder_lock(folder: str | Path, command: str) -> Iterator[Path]:
    """Hold ``folder``'s lock while the block runs: one writer per folder. The folder is
    created where missing, and removed again on release if it is then empty. The lock file
    names its owner (command, pid, host, start time); a second writer gets
    :class:`FolderBusyError` naming it. The file is removed on release; one left by a killed
    command is taken over (its lock died with it)."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{path} exists and is not a folder")
    created = not path.exists()
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_NAME
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        if not _try_lock(fd):
            os.close(fd)
            raise FolderBusyError(
                f"{path} is being written by {_owner_text(lock)}: wait for it to finish or "
                "stop it, or choose another --out"
            )
        # The file may have been removed (and made again) by its last owner between the open
        # and the lock: then this lock is on a name no one else sees, so take it again.
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        owner = {"command": command, "pid": os.getpid(), "host": socket.gethostname(),
                 "started": time.time()}  # fmt: skip
        os.ftruncate(fd, 0)
        os.write(fd, (json.dumps(owner) + "\n").encode())
        yield lock
    finally:
        # Removed while still held, so that no one locks the old file after it.
        try:
            lock.unlink(missing_ok=True)
        finally:
            os.close(fd)
        if created:
            with suppress(OSError):  # (a folder written since, or gone already, stays as it is)
                if not any(path.iterdir()):
                    path.rmdir()  # nothing was written: the folder goes as it came
