"""The tuned gains of a ``designer tune`` output directory, for a fair comparison.

``designer simulate SPEC --compare all --tuned DIR`` and ``designer claims SPEC --tuned DIR`` run
every law at the gains ``designer tune SPEC`` found for it: ``DIR/tune.json`` states the protocol
(seed, budget, objective) and which laws have a feasible design; ``DIR/<law>.toml`` is each such
law's tuned spec, read through the one spec reader.  A law without a tuned design keeps the gains
the comparison gives it otherwise (and the comparison says so).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SpecError
from ..laws import variant_key
from ..spec import Spec, load_spec

__all__ = ["TUNE_JSON", "Tuned", "load_tuned"]

TUNE_JSON = "tune.json"


@dataclass(frozen=True)
class Tuned:
    """The tuned designs of one directory.

    Attributes
    ----------
    directory : str
    specs : dict
        ``{variant key: designer.spec.Spec}`` of every law with a tuned design.
    infeasible : dict
        ``{variant key: why}`` of the laws tuned without a feasible design.
    protocol : dict
        ``seed``, ``budget``, ``objective`` (weights and scales) and ``text``: the same for every law.
    """

    directory: str
    specs: dict = field(default_factory=dict)
    infeasible: dict = field(default_factory=dict)
    protocol: dict = field(default_factory=dict)

    def gains(self, key: str) -> dict | None:
        """The tuned gains of variant ``key`` (None: not tuned, or no feasible design)."""
        s = self.specs.get(key)
        return dict(s.gains) if s is not None else None

    def differentiator(self, key: str):
        """The tuned ``[differentiator]`` of variant ``key`` (designer tune searches its speed with
        the gains; None: not tuned, or the spec has no sensing path)."""
        s = self.specs.get(key)
        return s.differentiator if s is not None else None

    def describe(self) -> str:
        """The protocol in words, for the claims' evidence and the report."""
        p = self.protocol
        weights = ", ".join(f"{k} {v:g}" for k, v in p.get("objective", {}).get("weights", {}).items() if v)
        text = (f"tuned comparison ({self.directory}): {p.get('text', '')}; budget {p.get('budget')} evaluations per "
                f"law, seed {p.get('seed')}, objective weights {weights}")  # fmt: skip
        if self.infeasible:
            text += "; without a feasible tuned design (their comparison gains kept): " + ", ".join(self.infeasible)
        return text


def load_tuned(directory, spec: Spec) -> Tuned:
    """The tuned designs ``designer tune`` wrote into ``directory`` for ``spec``.

    Raises
    ------
    designer.errors.SpecError
        ``--tuned``: no readable ``tune.json``, a directory tuned from another spec, or a
        ``<law>.toml`` that is not that law's (the message says which).
    """
    d = Path(directory)
    try:
        doc = json.loads((d / TUNE_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SpecError("--tuned", f"{str(d)!r} holds no readable {TUNE_JSON} of designer tune ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("laws"), dict):
        raise SpecError("--tuned", f"{str(d / TUNE_JSON)!r} is not designer tune's document (no 'laws')")
    if doc.get("spec_sha256") not in (None, spec.sha256):
        raise SpecError("--tuned", f"{str(d)!r} was tuned from another spec (sha256 {str(doc['spec_sha256'])[:16]}, "
                                   f"this one {spec.sha256[:16]}): tune this spec first")  # fmt: skip
    specs, infeasible = {}, {}
    for key, law in doc["laws"].items():
        if not law.get("feasible"):
            infeasible[key] = (law.get("binding") or {}).get("text", "infeasible")
            continue
        path = d / f"{key}.toml"
        try:
            tuned = load_spec(path)
        except SpecError as exc:
            raise SpecError("--tuned", f"{str(path)!r}: {exc.key}: {exc.message}") from None
        if variant_key(tuned.law, tuned.gains) != key:
            raise SpecError("--tuned", f"{str(path)!r} holds the law {variant_key(tuned.law, tuned.gains)!r}, not {key!r}")
        specs[key] = tuned
    protocol = {"seed": doc.get("seed"), "budget": doc.get("budget"), "objective": doc.get("objective", {}),
                "text": doc.get("protocol", "")}  # fmt: skip
    return Tuned(str(d), specs, infeasible, protocol)
