"""``designer verify DIR``: the generated C against the Python reference and the model itself.

1. The directory is checked (:mod:`designer.verification.manifest`): the design is regenerated from
   the spec stored in the manifest, and DIR must hold exactly its files, byte for byte, listed
   with their hashes, the spec with its own; a hand-edited, missing or stale file (or a manifest
   re-hashed after an edit) is refused, not tested.  Only the checked bytes are compiled, in a
   private directory (DIR is never on an include path).
2. The C is compiled into a shared library with strict warnings and ``-ffp-contract=off`` (no
   fused multiply-add, so the C performs exactly the operations the Python reference does) and
   loaded with ctypes; the structs are laid out from the model rebuilt from the spec stored in
   the manifest.
3. Both are driven with the same input sequences: a closed-loop run of the nominal plant (the
   Python reference in the loop, its inputs replayed into the C), seeded random sequences over
   several decades with the estimator randomly on and off, edge cases of e2 -- 0, -0,
   +-1e-300, subnormals -- on and off the surface, and inputs with NaN and +-inf injected.
4. A third evaluation shares nothing with the printers: the model's signals, substituted into one
   expression per output and evaluated by casadi (:mod:`designer.casadi_bridge`), stepped by
   forward Euler.

Pass criteria (double precision): C vs Python, every sample and every output and next state,
identical on the host and under the sanitizers (the same operations on the same libm: any
difference, even one ulp of a constant, is a bug) and ``|c - py| <= 1e-12 M`` off the host
(another libm), M the magnitude of the terms (non-finite values must match exactly); C vs model, one
step at a time from the C's own state (so that legitimate rounding differences cannot
accumulate through an integrating state), per sequence and output or next state,
``max|c - m| / max M <= 1e-12`` where M is the magnitude of the terms the value is made of (sums
and products of absolute values): near the sliding surface sigma is a small difference of large
terms, and two correct evaluation orders legitimately differ there by a few ulps of the terms; and every output finite on the edge cases.  For float32 see
:mod:`designer.errbound`.
"""

from __future__ import annotations

from .host import CController, load_reference, open_controller, verify_host
from .manifest import Generated, load_generated
from .report import REL_BOUND, VerifyReport
from .targets import TARGETS, tools_missing, verify_target

__all__ = ["verify", "VerifyReport", "REL_BOUND", "load_generated", "Generated", "TARGETS", "tools_missing",
           "open_controller", "load_reference", "CController", "verify_host"]  # fmt: skip


def verify(out_dir, target: str = "host") -> VerifyReport:
    """Verify the generated directory ``out_dir`` on ``target``: ``"host"`` loads the C with
    ctypes; ``"ppc"``, ``"armhf"`` (emulated) and ``"sanitize"`` run the generated harness.

    Returns
    -------
    VerifyReport
        ``.ok`` is the verdict; ``.format()`` the text report, ``.as_dict()`` the JSON one.
    """
    gen = load_generated(out_dir)
    if target == "host":
        return verify_host(gen)
    return verify_target(gen, target)
