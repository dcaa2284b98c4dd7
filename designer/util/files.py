"""Staged, all-or-nothing writes of a set of files, and their hashes.

The files are staged in a temporary directory and moved into place.  Into an existing target
directory they are staged *inside* it (so a target that is a mount point, or whose parent is
read-only, works: every move is a rename within one file system) and each file replaces its old
self atomically, ``last`` (the manifest) last, so a reader that trusts the manifest never sees a
mixed set; files a previous design wrote and this one does not (``remove``) go after it.  A new
target directory is staged beside it and renamed into existence in one step (or, when its parent
refuses, created and filled as above).  Staging folders carry the writer's process id
(``.designer-stage-<pid>-...``): one whose process is gone -- killed mid-write -- is removed by the
next write.  An empty target and a symbolic link to a missing directory are refused.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
from contextlib import contextmanager
from pathlib import Path

from ..errors import DesignerError

__all__ = ["write_files", "write_file", "staged_directory", "sha256", "STAGE_PREFIX", "check_out_dir", "make_out_dir"]


def sha256(data) -> str:
    """Hex SHA-256 of text (UTF-8) or bytes."""
    return hashlib.sha256(data.encode("utf-8") if isinstance(data, str) else data).hexdigest()


#: the name of a staging folder begins with this and the writer's process id
STAGE_PREFIX = ".designer-stage-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists, but is someone else's
        return True
    return True


def _clean_stale(folder: Path, infix: str = "") -> None:
    """Remove staging folders in ``folder`` left by writers that are gone (killed mid-write)."""
    try:
        entries = list(folder.iterdir())
    except OSError:
        return
    for p in entries:
        if not p.name.startswith(STAGE_PREFIX) or not p.is_dir() or p.is_symlink():
            continue
        pid, _, rest = p.name[len(STAGE_PREFIX):].partition("-")
        if pid.isdigit() and rest.startswith(infix) and not _alive(int(pid)):
            shutil.rmtree(p, ignore_errors=True)


def _stage(folder: Path, infix: str = "") -> Path:
    """A fresh staging folder in ``folder``, created with mode 0777 less the umask -- what any
    directory the tool makes gets (``tempfile.mkdtemp``'s 0700 would become the mode of a new
    target directory renamed into place)."""
    for _ in range(100):
        path = folder / f"{STAGE_PREFIX}{os.getpid()}-{infix}{secrets.token_hex(6)}"
        try:
            os.mkdir(path, 0o777)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free staging name in {str(folder)!r}")


def check_out_dir(out_dir) -> Path:
    """``out_dir`` as a path, when it can be an output directory: refused (``DesignerError``) when
    it is empty (it would mean the current directory), a symbolic link to nothing (writing would
    create the link's target, parents and all) or an existing file that is not a directory."""
    if not str(out_dir).strip():
        raise DesignerError("--out must name a directory (got an empty string)")
    out = Path(out_dir)
    if out.is_symlink() and not out.exists():
        raise DesignerError(f"--out {str(out)!r} is a symbolic link to {os.readlink(out)!r}, which does not exist")
    if out.exists() and not out.is_dir():
        raise DesignerError(f"--out {str(out)!r} exists and is not a directory")
    return out


def make_out_dir(out_dir) -> Path:
    """The output directory ``out_dir`` (:func:`check_out_dir`), created with its parents if need
    be; a directory that cannot be made is a ``DesignerError``."""
    out = check_out_dir(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DesignerError(f"cannot create {str(out)!r}: {exc.strerror or exc}") from None
    return out


def write_files(files: dict, out_dir, last="manifest.json", remove=()) -> Path:
    """Stage ``files`` (name -> text or bytes) and move them into ``out_dir``, ``last`` last, then
    delete the files named in ``remove`` that ``files`` does not hold (see the module docstring)."""
    out = check_out_dir(out_dir)
    if not out.exists():
        parent = out.absolute().parent
        infix = f"{out.name}."
        try:
            parent.mkdir(parents=True, exist_ok=True)
            _clean_stale(parent, infix)
            stage = _stage(parent, infix)
        except OSError:
            stage = None  # a parent that refuses: create the directory and fill it from inside
        if stage is not None:
            try:
                _fill(stage, files)
                os.rename(stage, out)
                return out
            except OSError as exc:
                raise DesignerError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from None
            finally:
                if stage.exists():
                    shutil.rmtree(stage, ignore_errors=True)
        try:
            out.mkdir(parents=True)
        except OSError as exc:
            raise DesignerError(f"cannot create {str(out)!r}: {exc.strerror or exc}") from None
    _clean_stale(out)
    _clean_stale(out.absolute().parent, f"{out.name}.")  # a new DIR's staging, killed before its rename
    try:
        stage = _stage(out)
    except OSError as exc:
        raise DesignerError(f"cannot write into {str(out)!r}: {exc.strerror or exc}") from None
    try:
        _fill(stage, files)
        for name in sorted(files, key=lambda n: n == last):
            os.replace(stage / name, out / name)
        for name in sorted(set(remove) - set(files)):
            if (out / name).is_file() or (out / name).is_symlink():
                (out / name).unlink()
    except OSError as exc:
        raise DesignerError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from None
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return out


def _fill(stage: Path, files: dict) -> None:
    for name, data in files.items():
        (stage / name).write_bytes(data.encode("utf-8") if isinstance(data, str) else data)


def write_file(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` all or nothing: staged in a temporary file beside it, then renamed
    over it in one step (a reader sees the old file or the new one, never a part)."""
    out = Path(path)
    if out.is_dir():
        raise DesignerError(f"--out {str(out)!r} is a directory")
    parent = out.resolve().parent
    tmp = parent / f".{out.name}.{os.getpid()}.{secrets.token_hex(4)}"
    try:
        parent.mkdir(parents=True, exist_ok=True)
        # O_EXCL and mode 0666: a fresh file with the permissions the umask gives any other output
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise DesignerError(f"cannot write into {str(parent)!r}: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, out)
    except OSError as exc:
        raise DesignerError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return out


def _tree(root: Path) -> dict:
    """``{relative path: bytes}`` of every file below ``root``."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@contextmanager
def staged_directory(out_dir, last: str | None = None):
    """A private folder to write a whole output into, moved into ``out_dir`` only when the block
    ends normally (:func:`write_files`' all-or-nothing move, ``last`` last); on an exception -- a
    full disk, an interrupt -- the folder goes and ``out_dir`` is as it was.

    Yields
    ------
    pathlib.Path
        The folder to write into (subfolders allowed).
    """
    out = check_out_dir(out_dir)
    parent = out.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        _clean_stale(parent, f"{out.name}.")
        stage = _stage(parent, f"{out.name}.")
    except OSError as exc:
        raise DesignerError(f"cannot write into {str(parent)!r}: {exc.strerror or exc}") from None
    try:
        yield stage
        files = _tree(stage)
        for sub in sorted({Path(n).parent for n in files} - {Path(".")}):
            try:
                (out / sub).mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise DesignerError(f"cannot create {str(out / sub)!r}: {exc.strerror or exc}") from None
        _move_tree(files, out, last)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _move_tree(files: dict, out: Path, last: str | None) -> None:
    """Write ``files`` (relative paths) into ``out``: one staged write per folder."""
    by_folder: dict = {}
    for name, data in files.items():
        by_folder.setdefault(str(Path(name).parent), {})[Path(name).name] = data
    for folder in sorted(by_folder, key=lambda f: f == "."):  # the top folder (its ``last``) last
        write_files(by_folder[folder], out / folder if folder != "." else out, last=last or "")
