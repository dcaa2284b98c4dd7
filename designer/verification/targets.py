"""``designer verify DIR --target ppc|armhf|sanitize``: the generated C off the host's ctypes path.

The controller is compiled together with a harness generated from its interface
(``templates/c/harness.c.jinja``): the harness reads input rows from stdin and prints output rows
on stdout, reals as C99 hexadecimal floating constants (``%a`` written, ``strtod`` read) -- exact
and independent of the byte order -- ints in decimal; a line ``R`` resets parameters and state
between sequences.  The program runs

* ``ppc``: cross-compiled for 32-bit big-endian PowerPC (``powerpc-linux-gnu-gcc``), under
  ``qemu-ppc``;
* ``armhf``: cross-compiled for 32-bit ARM hard-float (``arm-linux-gnueabihf-gcc``), under
  ``qemu-arm``;
* ``sanitize``: natively, built with ``-fsanitize=address,undefined -fno-sanitize-recover=all``
  (the first finding aborts the run, and the run fails).

The sequences, the Python reference, the casadi model and the pass criteria are those of
:mod:`designer.verification` -- the very same functions; only the way the C is executed differs.
Every build uses ``-std=c99 -O2 -ffp-contract=off -Wall -Wextra -Werror -pedantic``:
``-ffp-contract=off`` matters most on PowerPC and ARM, whose compilers would otherwise fuse
``a*b + c`` into one multiply-add with a different rounding.  Binaries are linked ``-static`` when
the cross libc has a static archive, else run under ``qemu -L <sysroot>``.  For ``ppc`` the static
executable's Power ISA 3.0 ``mffs*`` instructions (inside glibc's sin, cos ...) are rewritten to
the plain ``mffs`` a pre-ISA-3.0 processor executes them as, because qemu-ppc 7.2 rejects them
(:func:`patch_isa300_mffs`).
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..codegen import Target as PrintTarget
from ..codegen.c import BACKEND as C
from ..errors import DesignerError
from ..ir import StepIR
from ..util.cc import FLAGS, STRICT, compiler, failure
from .compare import compare
from .manifest import Generated
from .report import VerifyReport
from .sequences import verify_sequences

__all__ = ["TARGETS", "Target", "verify_target", "tools_missing", "patch_isa300_mffs", "HARNESS_CFLAGS"]

HARNESS_CFLAGS = STRICT
SANITIZE_FLAGS = FLAGS["sanitize"]
RUN_TIMEOUT = 600


@dataclass(frozen=True)
class Target:
    key: str
    description: str
    cc: str | None  # None: the host compiler (verify.compiler())
    emulator: str | None
    sysroot: str | None
    extra_flags: tuple = ()
    isa300_mffs_to_mffs: bool = False  # see patch_isa300_mffs


TARGETS = {
    "ppc": Target("ppc", "32-bit big-endian PowerPC, qemu-ppc", "powerpc-linux-gnu-gcc", "qemu-ppc",
                  "/usr/powerpc-linux-gnu", isa300_mffs_to_mffs=True),
    "armhf": Target("armhf", "32-bit ARM hard-float, qemu-arm", "arm-linux-gnueabihf-gcc", "qemu-arm",
                    "/usr/arm-linux-gnueabihf"),
    "sanitize": Target("sanitize", "host, -fsanitize=address,undefined", None, None, None, SANITIZE_FLAGS),
}  # fmt: skip


def tools_missing(target: str) -> list[str]:
    """The programs ``target`` needs that are not on PATH (empty: it can run here)."""
    t = TARGETS[target]
    need = [t.cc or compiler(), *([t.emulator] if t.emulator else [])]
    return [p for p in need if shutil.which(p) is None]


def harness_source(ir: StepIR, meta: dict) -> dict[str, str]:
    """The C test harness of the controller printed from ``ir`` (``templates/c/harness.c.jinja``)."""
    return C.tool("harness", PrintTarget(ir, meta))


def build_harness(gen: Generated, target: Target, work) -> tuple[list[str], str]:
    """Compile the verified controller sources and the harness for ``target`` in ``work`` (a
    private directory: nothing else is on the include path); returns (command to run it,
    description of the tool chain)."""
    spec = gen.spec
    name = spec.name
    work = Path(work)
    header, source, harness = C.file("header", name), C.file("source", name), C.file("harness", name)
    sources = {header: gen.text(header), source: gen.text(source), **harness_source(gen.ir, spec.meta)}
    for fname, text in sources.items():
        (work / fname).write_text(text, encoding="utf-8")
    cc = target.cc or compiler()
    if shutil.which(cc) is None:
        raise DesignerError(f"--target {target.key}: {cc} not found (apt-get install {_package(cc)})")
    if target.emulator and shutil.which(target.emulator) is None:
        raise DesignerError(f"--target {target.key}: {target.emulator} not found (apt-get install qemu-user)")
    static = bool(target.sysroot) and (Path(target.sysroot) / "lib" / "libc.a").is_file()
    exe = work / f"{name}_harness_{target.key}"
    cmd = [cc, *HARNESS_CFLAGS, *target.extra_flags, *(["-static"] if static else []),
           "-o", str(exe), str(work / harness), str(work / source), "-lm"]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise failure(f"the harness for --target {target.key}", res.stderr)
    patched = patch_isa300_mffs(exe) if target.isa300_mffs_to_mffs and static else 0
    run = [str(exe)]
    if target.emulator:
        run = [target.emulator, *([] if static else ["-L", target.sysroot]), str(exe)]
    desc = _first_line([cc, "--version"])
    if target.emulator:
        desc += f", {'-static' if static else '-L ' + target.sysroot}, {_first_line([target.emulator, '--version'])}"
    if patched:
        desc += f", {patched} ISA 3.0 mffs* forms executed as mffs"
    if target.extra_flags:
        desc += ", " + " ".join(f for f in target.extra_flags if f.startswith("-fsan"))
    return run, desc


_ISA300_MFFS = (1, 20, 21, 22, 23, 24)  # mffsce, mffscdrn, mffscdrni, mffscrn, mffscrni, mffsl


def patch_isa300_mffs(exe) -> int:
    """Rewrite the Power ISA 3.0 forms of ``mffs`` in a static 32-bit big-endian PowerPC
    executable's code into plain ``mffs``; returns how many.

    Debian's PowerPC glibc uses ``mffscrni``/``mffscrn``/``mffsl`` in sin, cos, exp ... (to
    switch the rounding mode cheaply).  It may: the ISA encodes them so that a processor before
    ISA 3.0 executes them as ``mffs``, and glibc then sets the rounding mode itself when the
    hwcap says ISA < 3.0 -- always the case on a 32-bit PowerPC.  qemu-ppc 7.2 instead raises
    SIGILL for them (no 32-bit CPU model has ISA 3.0).  The rewrite makes the emulator execute
    what a pre-ISA-3.0 processor -- the classic 32-bit PowerPC of the board -- executes.  Only
    words in executable sections whose primary opcode is 63, extended opcode 583 (mffs) and
    bits 11-15 one of the ISA 3.0 variants are touched.
    """
    data = bytearray(Path(exe).read_bytes())
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 2:
        raise DesignerError(f"{exe}: not a 32-bit big-endian ELF file")
    shoff = struct.unpack_from(">I", data, 0x20)[0]
    shentsize, shnum = struct.unpack_from(">HH", data, 0x2E)
    count = 0
    for i in range(shnum):
        _, typ, flags, _, off, size = struct.unpack_from(">IIIIII", data, shoff + i * shentsize)
        if typ != 1 or not flags & 0x4:  # SHT_PROGBITS with SHF_EXECINSTR
            continue
        for pos in range(off, off + size - 3, 4):
            w = struct.unpack_from(">I", data, pos)[0]
            if w >> 26 == 63 and (w >> 1) & 0x3FF == 583 and (w >> 16) & 0x1F in _ISA300_MFFS:
                struct.pack_into(">I", data, pos, w & ~(0x3FF << 11))
                count += 1
    Path(exe).write_bytes(bytes(data))
    return count


def _package(cc: str) -> str:
    return {"powerpc-linux-gnu-gcc": "gcc-powerpc-linux-gnu libc6-dev-powerpc-cross",
            "arm-linux-gnueabihf-gcc": "gcc-arm-linux-gnueabihf libc6-dev-armhf-cross"}.get(cc, "gcc")  # fmt: skip


def _first_line(cmd) -> str:
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
        return (res.stdout.splitlines() or [cmd[0]])[0].strip()
    except (OSError, subprocess.TimeoutExpired):
        return cmd[0]


# --------------------------------------------------------------------------- the protocol
def _real(v: float) -> str:
    return float(v).hex()


def encode_sequences(ir: StepIR, seqs) -> str:
    """The harness input for ``seqs``: R before every sequence, one S line per row (after an X
    line setting the state, for a sequence that sets it), Q."""
    kinds = [i.ctype for i in ir.inputs]
    lines = []
    for seq in seqs:
        lines.append("R")
        for i, row in enumerate(seq.inputs):
            if seq.states is not None:
                lines.append("X " + " ".join(_real(v) for v in seq.states[i]))
            fields = (str(int(v)) if k == "int" else _real(v) for k, v in zip(kinds, row))
            lines.append("S " + " ".join(fields))
    lines.append("Q")
    return "\n".join(lines) + "\n"


def decode_outputs(ir: StepIR, text: str, counts) -> list[np.ndarray]:
    """Output lines back into one array per sequence (``counts`` rows each)."""
    names = [o.name for o in ir.outputs]
    types = {n: ir.output_types.get(n, "real") for n in names}
    parse = [int if types[o] == "int" else float.fromhex for o in names]
    lines = text.splitlines()
    if len(lines) != sum(counts):
        raise DesignerError(f"the harness answered {len(lines)} rows, expected {sum(counts)}")
    rows = []
    for k, line in enumerate(lines):
        f = line.split()
        if not f or f[0] != "O" or len(f) != len(names) + 1:
            raise DesignerError(f"the harness answered {line[:60]!r} to row {k + 1}")
        try:
            rows.append([float(p(v)) for p, v in zip(parse, f[1:])])
        except ValueError:
            raise DesignerError(f"the harness answered a malformed number in row {k + 1}: {line[:60]!r}") from None
    arr = np.array(rows, dtype=float).reshape(-1, len(names))
    out, start = [], 0
    for n in counts:
        out.append(arr[start : start + n])
        start += n
    return out


def run_harness(run_cmd, ir: StepIR, seqs, target_key: str) -> list[np.ndarray]:
    env = dict(os.environ)
    if target_key == "sanitize":
        env.setdefault("ASAN_OPTIONS", "abort_on_error=0:halt_on_error=1")
        env.setdefault("UBSAN_OPTIONS", "halt_on_error=1:print_stacktrace=1")
    try:
        res = subprocess.run(run_cmd, input=encode_sequences(ir, seqs), capture_output=True, text=True,
                             timeout=RUN_TIMEOUT, env=env)  # fmt: skip
    except subprocess.TimeoutExpired:
        raise DesignerError(f"--target {target_key}: the harness did not finish in {RUN_TIMEOUT} s") from None
    if res.returncode != 0 or res.stderr.strip():
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        key = next((ln for ln in lines if "runtime error" in ln or "ERROR:" in ln), lines[0] if lines else "")
        raise DesignerError(f"--target {target_key}: the harness exited with status {res.returncode}: "
                            f"{key.strip() or res.stdout.splitlines()[-1:] or '(no output)'}")  # fmt: skip
    return decode_outputs(ir, res.stdout, [len(s.inputs) for s in seqs])


def verify_target(gen: Generated, target: str) -> VerifyReport:
    """:func:`designer.verification.verify` on ``target`` (see the module docstring)."""
    if target not in TARGETS:
        raise DesignerError(f"unknown target {target!r} (host, {', '.join(TARGETS)})")
    t = TARGETS[target]
    seqs = verify_sequences(gen.model, gen.reference)
    with tempfile.TemporaryDirectory(prefix=f"designer-{target}-") as work:
        run_cmd, desc = build_harness(gen, t, work)
        c_outs = run_harness(run_cmd, gen.ir, seqs, target)
    return compare(gen.model, gen.ir, gen.reference, seqs, c_outs, target, desc)
