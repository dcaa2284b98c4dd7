"""The C compiler: one flag table, one way to compile, and a cache of built shared libraries.

Every build of generated C goes through :func:`compile_shared` (or :func:`compile_object`), with
the flags of :data:`FLAGS`, so that the code verified is the code simulated and measured.  A
shared library is cached on disk by the hash of its sources, flags and compiler (a second
``designer check`` of the same design, or a sweep's workers, do not compile again); the cache
lives under the user cache directory (``$XDG_CACHE_HOME/designer``, ``~/.cache/designer``) or
``$DESIGNER_CACHE_DIR`` and keeps the :data:`CACHE_ENTRIES` most recently used libraries.
"""

from __future__ import annotations

import hashlib
import os
import platform
import re
import shutil
import subprocess
import tempfile
import threading
from functools import lru_cache
from pathlib import Path

import platformdirs

from ..errors import DesignerError

#: every compiler flag the project uses, by purpose -- the one table (verify, the engine, the
#: targets, the tests and the benchmarks all take theirs from here)
FLAGS = {
    "std": ("-std=c99",),
    "opt": ("-O2",),
    # no fused multiply-add: the C performs exactly the operations the Python reference does
    "exact": ("-ffp-contract=off",),
    "warnings": ("-Wall", "-Wextra", "-Werror", "-pedantic"),
    # the static-analysis builds add these (the generated code is clean under them too)
    "warnings_extra": ("-Wshadow", "-Wconversion", "-Wdouble-promotion", "-Wstrict-prototypes",
                       "-Wmissing-prototypes", "-Wfloat-conversion"),
    "shared": ("-fPIC", "-shared"),
    # an FMU exports only the FMI functions (the headers mark them visible): two FMUs in one
    # process cannot bind each other's <name>_step
    "fmu": ("-fvisibility=hidden",),
    "sanitize": ("-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"),
    # the closed-loop engine's library, whose batch entry runs many loops per call in vector lanes
    # (templates/c/batch.c.jinja): `#pragma omp simd` without the OpenMP runtime; the controller's
    # step inlined into the batch loop (a shared library's functions are interposable otherwise);
    # and two assumptions that let the compiler turn the loop's branches into selects and libm's
    # sqrt into an instruction without changing one result: no FP trap is ever observed, libm sets
    # no errno.  Never fast-math: every operation stays the IEEE operation the C spells out.
    "vector": ("-fopenmp-simd", "-fno-semantic-interposition", "-fno-trapping-math", "-fno-math-errno"),
    # x86-64's level 3 (AVX2: four doubles a vector), on a host that has it (host_vector_flags);
    # its FMA instructions are never used for a * b + c: "exact" forbids the contraction
    "vector_x86_64_v3": ("-march=x86-64-v3",),
}


def flags(*names: str) -> tuple[str, ...]:
    """The flags of the named groups of :data:`FLAGS`, in order."""
    return tuple(f for n in names for f in FLAGS[n])


#: what every build of generated C uses
STRICT = flags("std", "opt", "warnings", "exact")
#: the name of a cached library's folder
_KEY = re.compile(r"[0-9a-f]{32}\Z")
CACHE_ENTRIES = 64
#: how many lines of a failed compilation the error message keeps
ERROR_LINES = 40


#: the CPU features of x86-64 level 3 as /proc/cpuinfo names them (abm: LZCNT)
X86_64_V3_FEATURES = frozenset({"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"})


@lru_cache(maxsize=1)
def host_vector_flags() -> tuple[str, ...]:
    """The flags of the engine's library on this host: :data:`FLAGS` ``"vector"``, plus
    ``"vector_x86_64_v3"`` on an x86-64 Linux host whose CPU has every feature of that level
    (elsewhere the same C builds for the baseline: the batch loop is portable C)."""
    extra = FLAGS["vector"]
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return extra
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return extra
    line = next((ln for ln in text.splitlines() if ln.startswith("flags")), "")
    if X86_64_V3_FEATURES <= set(line.partition(":")[2].split()):
        return extra + FLAGS["vector_x86_64_v3"]
    return extra


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise DesignerError("no C compiler found (set CC or install gcc)")
    return cc


@lru_cache(maxsize=8)
def compiler_version(cc: str | None = None) -> str:
    cc = cc or compiler()
    try:
        res = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return (res.stdout.splitlines() or [cc])[0].strip()
    except (OSError, subprocess.TimeoutExpired):
        return cc


def cache_dir() -> Path:
    """The one root of every on-disk cache of the tool: ``$DESIGNER_CACHE_DIR`` when set, else the
    user cache directory (``$XDG_CACHE_HOME/designer``, ``~/.cache/designer``).

    Under it: the compiled shared libraries (this module), ``proofs/`` (the symbolic proofs,
    :mod:`designer.util.cache`) and ``templates/`` (Jinja2's bytecode,
    :mod:`designer.codegen.render`) -- so setting the variable moves them all (the tests point it
    at a fresh temporary directory)."""
    base = os.environ.get("DESIGNER_CACHE_DIR")
    if base:
        return Path(base)
    return Path(platformdirs.user_cache_dir("designer", appauthor=False))


def failure(what: str, stderr: str) -> DesignerError:
    """The error for a failed compilation: the first :data:`ERROR_LINES` lines of the output."""
    lines = [ln for ln in stderr.strip().splitlines() if ln.strip()] or ["(no output)"]
    more = f"\n... ({len(lines) - ERROR_LINES} more lines)" if len(lines) > ERROR_LINES else ""
    return DesignerError(f"compiling {what} failed:\n" + "\n".join(lines[:ERROR_LINES]) + more)


def _run(cmd, what):
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired:
        raise DesignerError(f"compiling {what} did not finish in 600 s") from None
    except OSError as exc:  # CC names no runnable program
        raise DesignerError(f"cannot run the C compiler {cmd[0]!r} ({exc.strerror}); set CC or install gcc") from None
    if res.returncode != 0:
        raise failure(what, res.stderr)


def compile_object(sources: dict[str, str], main: str, extra=()) -> None:
    """Compile ``main`` of ``sources`` (file name -> C text) to an object with :data:`STRICT`, in a
    private directory: a build check, nothing is kept or run."""
    with tempfile.TemporaryDirectory(prefix="designer-cc-") as work:
        w = Path(work)
        for name, text in sources.items():
            (w / name).write_text(text, encoding="utf-8")
        _run([compiler(), *STRICT, *extra, "-c", str(w / main), "-o", str(w / "out.o")], main)


def compile_shared(sources: dict[str, str], what: str, libname: str = "lib", cache: bool = True, extra=(),
                   units=None) -> Path:  # fmt: skip
    """Build ``sources`` (file name -> C text; headers included) into a shared library.

    The files are written into a private directory (never compiled from a caller's folder, so
    no other file can be picked up by an include), compiled with ``FLAGS["strict"]`` and
    ``FLAGS["shared"]``, and the library is returned from the cache when the same sources were
    built before.  ``units``: the translation units among the sources (default: every ``.c``
    file; a ``.c`` file left out is only included by another).
    """
    cc = compiler()
    opts = (*STRICT, *FLAGS["shared"], *extra)
    h = hashlib.sha256()
    for part in (compiler_version(cc), " ".join(opts), "" if units is None else " ".join(sorted(units))):
        h.update(part.encode() + b"\0")
    for name in sorted(sources):
        h.update(name.encode() + b"\0" + sources[name].encode() + b"\0")
    key = h.hexdigest()[:32]
    root = cache_dir()
    lib = root / key / f"{libname}.so"
    if cache and lib.is_file():
        os.utime(lib.parent)
        return lib
    with tempfile.TemporaryDirectory(prefix="designer-cc-") as work:
        w = Path(work)
        for name, text in sources.items():
            (w / name).write_text(text, encoding="utf-8")
        out = w / f"{libname}.so"
        cfiles = [str(w / n) for n in sorted(sources) if n.endswith(".c") and (units is None or n in units)]
        _run([cc, *opts, "-o", str(out), *cfiles, "-lm"], what)
        if not cache:
            keep = Path(tempfile.mkdtemp(prefix="designer-lib-"))
            shutil.move(str(out), keep / out.name)
            return keep / out.name
        try:
            (root / key).mkdir(parents=True, exist_ok=True)
            # per thread: the loops of one process compile from a thread pool, possibly the same key
            tmp = root / key / f".{libname}.{os.getpid()}.{threading.get_ident()}.so"
            shutil.copyfile(out, tmp)
            os.replace(tmp, lib)  # atomic: concurrent builders of the same key agree
        except OSError:
            keep = Path(tempfile.mkdtemp(prefix="designer-lib-"))
            shutil.move(str(out), keep / out.name)
            return keep / out.name
    _prune(root)
    return lib


def _prune(root: Path):
    try:
        # only the libraries' own folders (named by their 32-digit key): the cache root also holds
        # the proofs and the compiled templates, which another process may be using right now
        entries = sorted((p for p in root.iterdir() if p.is_dir() and _KEY.match(p.name)),
                         key=lambda p: p.stat().st_mtime, reverse=True)  # fmt: skip
    except OSError:
        return
    for old in entries[CACHE_ENTRIES:]:
        shutil.rmtree(old, ignore_errors=True)
