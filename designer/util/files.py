"""Staged, all-or-nothing writes of a set of files, and their hashes.

The files are staged in a temporary directory next to the target and moved into place: a new
target directory is renamed into existence in one step; into an existing one each file is
replaced atomically, ``last`` (the manifest) last, so a reader that trusts the manifest never
sees a mixed set.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import DesignerError

__all__ = ["write_files", "sha256"]


def sha256(data) -> str:
    """Hex SHA-256 of text (UTF-8) or bytes."""
    return hashlib.sha256(data.encode("utf-8") if isinstance(data, str) else data).hexdigest()


def write_files(files: dict, out_dir, last="manifest.json") -> Path:
    """Stage ``files`` (name -> text or bytes) and move them into ``out_dir``, ``last`` last
    (see the module docstring)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise DesignerError(f"--out {str(out)!r} exists and is not a directory")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    except OSError as exc:
        raise DesignerError(f"cannot write into {str(parent)!r}: {exc.strerror or exc}") from None
    try:
        for name, data in files.items():
            (stage / name).write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
        if not out.exists():
            os.rename(stage, out)
            return out
        order = sorted(files, key=lambda n: n == last)
        for name in order:
            os.replace(stage / name, out / name)
    except OSError as exc:
        raise DesignerError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from None
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return out
