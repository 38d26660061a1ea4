"""Output folders written as a whole, and strict JSON.

A command writes its files into a staging folder inside the output folder and replaces the
earlier run's files only when it has something to show (commit): a run that fails before its
first sample, or a process that is killed, leaves the earlier results as they were. The files
of the earlier run that the new one does not write again are removed, so that no stale plot
sits beside a new CSV; files the user put there are never touched (the folder's manifest,
.cosim-files.json, names what cosim wrote). An exclusive lock (flock, released by the kernel
even after SIGKILL) refuses a second command into the same folder.

    with OutputFolder(out, "--out", owned=("results.csv", "summary.json")) as folder:
        path = folder.staged("results.csv")        # write here
        ...
        folder.commit()                            # or leave without: nothing replaced
"""
from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import math
import os
import shutil
from pathlib import Path

from ..master.errors import UserError

LOCK, MANIFEST, STAGING = ".cosim.lock", ".cosim-files.json", ".staging-"


def strict(obj):
    """obj with every non-finite float as None: JSON that every parser reads (no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    return obj


def dumps(obj, **kw) -> str:
    return json.dumps(strict(obj), allow_nan=False, **kw)


def json_digest(obj) -> str:
    """The sha256 of obj as strict JSON with sorted keys: the same after a round trip through a
    file (a cache entry's check that it holds what was written)."""
    return hashlib.sha256(dumps(obj, sort_keys=True).encode()).hexdigest()


def write_json(path: Path, obj, indent: int | None = 1):
    """Strict JSON, written atomically (a reader sees the old file or the new one, never half)."""
    write_text(path, dumps(obj, indent=indent) + "\n")


def write_text(path: Path, text: str):
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def usable_folder(path: Path, where: str, what: str = "output folder", field: str | None = None) -> Path:
    """path as a folder that exists or can be made, or a UserError naming where (the flag) and
    field (default: the path)."""
    path = Path(path)
    field = str(path) if field is None else field
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                raise UserError(where, field, f"{p} is a file, not a folder",
                                f"give a {what} that is a folder or does not exist yet")
            if not os.access(p, os.W_OK | os.X_OK):
                raise UserError(where, field, f"{p} is not writable", f"give a {what} you can write to")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(where, field, f"cannot create the {what}: {err.strerror}",
                        f"give a {what} you can write to") from None
    return path


def writable_folder(path: Path, where: str, what: str = "output folder") -> Path:
    """usable_folder, and a file can be written into it (a folder of /proc or /sys, a read-only
    or full file system cannot hold one), or a UserError naming where and the folder."""
    path = usable_folder(path, where, what)
    probe = path / f".cosim-probe.{os.getpid()}"
    try:
        probe.write_bytes(b"probe")
    except OSError as err:
        raise UserError(where, str(path), f"cannot hold files: {err.strerror or err}",
                        f"give a {what} on a file system you can write to (not under /proc or /sys)") from None
    finally:
        try:
            probe.unlink()
        except OSError:
            pass
    return path


class OutputFolder:
    """See the module docstring. where: the flag or file that named the folder (for errors);
    owned: the names (or glob patterns) a command of this kind writes, removed as stale when an
    earlier run without a manifest left them."""

    def __init__(self, path, where: str = "--out", owned=()):
        self.path, self.where, self.owned = Path(path), where, tuple(owned)
        self._lock_fd = None
        self.staging = None
        self.committed = False

    # -- lock -------------------------------------------------------------------------
    def __enter__(self):
        usable_folder(self.path, self.where)
        lock = self.path / LOCK
        for own in (lock, self.path / MANIFEST):    # cosim's own files: a folder or FIFO there is damage
            if (own.exists() or own.is_symlink()) and not own.is_file():
                raise UserError(self.where, str(own), "is not a regular file, but cosim keeps its "
                                f"{'lock' if own == lock else 'list of the files it wrote'} there",
                                "remove it (cosim writes it anew), or give another output folder")
        while True:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                os.close(fd)
                if err.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                owner = _read_pid(lock)
                raise UserError(self.where, str(self.path), "another cosim command is writing into this folder"
                                + (f" (pid {owner})" if owner else ""),
                                "wait for it to end, or give another output folder") from None
            try:                                  # the lock file we hold may have been unlinked
                same = os.fstat(fd).st_ino == os.stat(lock).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._lock_fd = fd
        for old in self.path.glob(STAGING + "*"):   # left by a killed command: we hold the lock
            if old.is_dir() and not old.is_symlink():
                shutil.rmtree(old, ignore_errors=True)
            else:
                old.unlink(missing_ok=True)
        self.staging = self.path / f"{STAGING}{os.getpid()}"
        self.staging.mkdir()
        return self

    def __exit__(self, *exc):
        shutil.rmtree(self.staging, ignore_errors=True)
        if self._lock_fd is not None:
            try:
                os.unlink(self.path / LOCK)
            except FileNotFoundError:
                pass
            os.close(self._lock_fd)
            self._lock_fd = None
        return False

    # -- files ------------------------------------------------------------------------
    def staged(self, name: str) -> Path:
        return self.staging / name

    def commit(self):
        """Move the staged files and folders in, then remove the earlier run's ones that were
        not written again."""
        new = sorted(p.name for p in self.staging.iterdir())
        manifest = self.path / MANIFEST
        try:
            old = set(json.loads(manifest.read_text()).get("files", []))
        except (OSError, ValueError, AttributeError):
            old = {p.name for pattern in self.owned for p in self.path.glob(pattern)}
        ours = old | {p.name for pattern in self.owned for p in self.path.glob(pattern)}
        for name in new:
            target = self.path / name
            if target.is_dir() and not target.is_symlink() and name not in ours:
                raise UserError(self.where, str(target), "is a folder cosim did not write",
                                "move it away, or give another output folder")
        for name in new:
            target = self.path / name
            if target.is_dir() and not target.is_symlink():   # a folder cannot be replaced in one rename
                os.rename(target, self.staging / f".old-{name}")
            os.replace(self.staging / name, target)
        for name in old - set(new):
            stale = self.path / name
            if stale.parent != self.path or name.startswith("."):     # a bare name of ours, never a path
                continue
            if stale.is_dir() and not stale.is_symlink():
                shutil.rmtree(stale, ignore_errors=True)
            elif stale.exists():
                stale.unlink()
        write_json(manifest, {"files": new})
        self.committed = True


def _read_pid(lock: Path) -> str:
    try:
        return lock.read_text().strip()
    except OSError:
        return ""
