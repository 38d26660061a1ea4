"""The run cache of the studies: one JSON file per run result, named by the run's key
(runs.RunSpec.key), each entry carrying the sha256 of the result it holds."""
from __future__ import annotations

import json
import os
import shutil
import threading
from pathlib import Path

from .. import interrupt
from ..runner.outputs import dumps, json_digest, usable_folder
from ..runner.summary import Status

CACHEABLE = (Status.OK, Status.UNCONTROLLABLE, Status.FAILED)   # what the simulation decided; never interrupted


class RunCache:
    """One JSON file per run result, named by its key, with the sha256 of the result it holds:
    an entry that is not exactly what put() wrote (truncated, edited, another file's bytes, the
    metrics lost) is a miss and is computed again."""

    def __init__(self, directory: Path, where: str = "--cache"):
        self.dir = usable_folder(directory, where, "cache folder")
        self.identified = self.dir / "identified"     # swapped vehicles' identifications (vehicles/identify.py)

    def get(self, key: str) -> dict | None:
        """The cached result, or None when absent, unreadable or not of a result's shape."""
        path = self.dir / f"{key}.json"
        try:
            if not path.is_file():             # absent, or a folder or a FIFO (which would block) in its place
                return None
            hit = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(hit, dict) or hit.pop("sha256", None) != json_digest(hit):
            return None
        ok = hit.get("status") in CACHEABLE and isinstance(hit.get("metrics"), dict) \
            and isinstance(hit.get("message", ""), str)
        return hit if ok else None

    def put(self, key: str, result: dict) -> bool:
        """Store a result the simulation decided; False (and nothing stored) for any other, or
        when the cache cannot be written (the result itself stays valid)."""
        if result.get("status") not in CACHEABLE:
            return False
        if interrupt.STATE.pending == interrupt.TIMEOUT:      # a run --timeout cut decided nothing
            return False
        path = self.dir / f"{key}.json"
        tmp = self.dir / f".{key}.{os.getpid()}.{threading.get_ident()}.tmp"
        try:
            if path.is_dir():                     # not ours to keep: an entry has this name
                shutil.rmtree(path)
            tmp.write_text(dumps({**result, "sha256": json_digest(result)}))
            os.replace(tmp, path)
        except OSError:
            tmp.unlink(missing_ok=True)
            return False
        return True


