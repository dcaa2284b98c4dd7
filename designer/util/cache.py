"""A disk cache of JSON results keyed by a structure and by the code that computed them.

Used for the symbolic proofs, which depend on a design's structure (law, p/q, filter order, the
plant expressions) but not on its numbers: a second ``designer check`` after a retune reads them
back.  Entries are JSON (never pickles: reading the cache cannot run code), live under the user
cache directory (:func:`designer.util.cc.cache_dir`) and are keyed by the SHA-256 of the key and
of the source of the modules named in :data:`CODE_PACKAGES`, so an edit to a proof invalidates
every entry it could have produced.  A cache that cannot be read or written is simply not used.
"""

from __future__ import annotations

import hashlib
import json
import os
from functools import lru_cache
from pathlib import Path

from .cc import cache_dir

__all__ = ["json_cached", "code_version", "CODE_PACKAGES"]

#: the packages whose source a cached proof depends on
CODE_PACKAGES = ("checks", "symbolic", "laws", "model", "spec", "util")


@lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 over the source of :data:`CODE_PACKAGES` (computed once per process)."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in CODE_PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def json_cached(namespace: str, key: str, compute):
    """``compute()``'s JSON-serialisable result, from the cache when this key and this code have
    computed it before.  ``DESIGNER_NO_CACHE=1`` bypasses the cache."""
    if os.environ.get("DESIGNER_NO_CACHE"):
        return compute()
    digest = hashlib.sha256(f"{namespace}\0{key}\0{code_version()}".encode()).hexdigest()
    path = cache_dir() / "proofs" / namespace / f"{digest}.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    value = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(value), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass
    return value
