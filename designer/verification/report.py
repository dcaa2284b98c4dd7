"""What ``designer verify`` found: one comparison row per output and next state, and the verdict."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["VerifyReport", "Comparison", "REL_BOUND", "MAX_DECISION_FRACTION"]

#: the pass bound, relative (see :mod:`designer.verification`)
REL_BOUND = 1e-12
#: at most this fraction of the samples may be left out of the model comparison as "at a
#: decision boundary": more would let a wrong step through unexamined
MAX_DECISION_FRACTION = 0.01


@dataclass
class Comparison:
    output: str
    cpy_abs: float = 0.0
    cpy_rel: float = 0.0
    cpy_rel_norm: float = 0.0  # normwise to the output's own scale: reported
    cpy_rel_mag: float = 0.0  # normwise to the magnitude of the terms: the criterion off the host
    cmodel_abs: float = 0.0
    cmodel_rel: float = 0.0


@dataclass
class VerifyReport:
    name: str
    target: str
    compiler: str
    precision: str
    sequences: list
    samples: int
    rows: list = field(default_factory=list)
    nonfinite: list = field(default_factory=list)
    mismatched_nonfinite: list = field(default_factory=list)
    #: float32 only: output -> (max |C - Python|, largest bound, max |C - Python|/bound)
    float_bound: dict = field(default_factory=dict)
    #: samples left out of the model comparison: a discontinuous decision within rounding
    decision_samples: int = 0
    #: the nominal sequences' samples with finite inputs within input_max that faulted ("seq: n of m")
    nominal_faults: list = field(default_factory=list)
    #: fields of the C's params_default that differ from the spec's values (host)
    params_mismatch: list = field(default_factory=list)
    #: helper calls where the C and the reference differ (host, :mod:`designer.verification.helpers`)
    helper_mismatch: list = field(default_factory=list)

    @property
    def decision_fraction(self) -> float:
        return self.decision_samples / self.samples if self.samples else 0.0

    @property
    def max_bound_ratio(self):
        return max((r for _, _, r in self.float_bound.values()), default=0.0)

    @property
    def max_cpy_rel_mag(self):
        return max((r.cpy_rel_mag for r in self.rows), default=0.0)

    @property
    def max_cpy_rel(self):
        return max((r.cpy_rel for r in self.rows), default=0.0)

    @property
    def max_cmodel_rel(self):
        return max((r.cmodel_rel for r in self.rows), default=0.0)

    @property
    def ok(self):
        if self.precision == "float32":
            c_ok = self.max_bound_ratio <= 1.0
        elif self.target in ("host", "sanitize"):
            # the same operations on the same libm: bit for bit, sample by sample (a bound would let
            # a constant changed in its last digit through: tests/test_mutation.py)
            c_ok = self.max_cpy_rel == 0.0
        else:
            # another processor's libm rounds pow/sin/exp differently by an ulp: the bound is then
            # 1e-12 of the magnitude of the terms, as for the model
            c_ok = self.max_cpy_rel_mag <= REL_BOUND
        return (c_ok and self.max_cmodel_rel <= REL_BOUND and not self.nonfinite and not self.mismatched_nonfinite
                and not self.nominal_faults and not self.params_mismatch and not self.helper_mismatch
                and self.decision_fraction <= MAX_DECISION_FRACTION)  # fmt: skip

    def failures(self) -> list[str]:
        """Why the report is not :attr:`ok`, one short phrase per criterion it fails (empty when ok)."""
        out = []
        if self.precision == "float32":
            if not self.max_bound_ratio <= 1.0:
                out.append(f"float32 C beyond its derived bound (ratio {self.max_bound_ratio:.3g})")
        elif self.target in ("host", "sanitize"):
            if self.max_cpy_rel != 0.0:
                out.append(f"C vs Python max rel {self.max_cpy_rel:.3g}, not 0")
        elif not self.max_cpy_rel_mag <= REL_BOUND:
            out.append(f"C vs Python max rel {self.max_cpy_rel_mag:.3g} > {REL_BOUND:g}")
        if not self.max_cmodel_rel <= REL_BOUND:
            out.append(f"C vs model max rel {self.max_cmodel_rel:.3g} > {REL_BOUND:g}")
        if self.nonfinite:
            out.append(f"non-finite outputs: {', '.join(self.nonfinite)}")
        if self.mismatched_nonfinite:
            out.append(f"non-finite values differ between C and Python: {', '.join(self.mismatched_nonfinite)}")
        if self.nominal_faults:
            out.append(f"faults on finite inputs within input_max: {'; '.join(self.nominal_faults)}")
        if self.params_mismatch:
            out.append(f"params_default differs from the spec in {', '.join(self.params_mismatch)}")
        if self.helper_mismatch:
            out.append(f"math helpers differ from the reference: {'; '.join(self.helper_mismatch)}")
        if not self.decision_fraction <= MAX_DECISION_FRACTION:
            out.append(f"{100 * self.decision_fraction:.2g} % of the samples at a decision boundary")
        return out

    def as_dict(self):
        """The report as ``designer verify --json`` prints it."""
        return {
            "name": self.name,
            "target": self.target,
            "compiler": self.compiler,
            "precision": self.precision,
            "sequences": self.sequences,
            "samples": self.samples,
            "bound_rel": REL_BOUND,
            # host and sanitize: C and Python must agree bit for bit; elsewhere within bound_rel
            "c_vs_python_bound_rel": 0.0 if self.target in ("host", "sanitize") else REL_BOUND,
            "outputs": {
                r.output: {
                    "c_vs_python_max_abs": r.cpy_abs,
                    "c_vs_python_max_rel": r.cpy_rel,
                    "c_vs_python_max_rel_normwise": r.cpy_rel_norm,
                    "c_vs_python_max_rel_magnitude": r.cpy_rel_mag,
                    "c_vs_model_max_abs": r.cmodel_abs,
                    "c_vs_model_max_rel_normwise": r.cmodel_rel,
                }
                for r in self.rows
            },
            "nonfinite_on_edge_cases": self.nonfinite,
            "model_samples_at_a_decision_boundary": self.decision_samples,
            "max_decision_fraction": MAX_DECISION_FRACTION,
            "faults_on_nominal_inputs": self.nominal_faults,
            "params_default_mismatch": self.params_mismatch,
            "helper_mismatch": self.helper_mismatch,
            "float32_bound": {o: {"max_abs_difference": d, "max_bound": b, "max_ratio": r}
                              for o, (d, b, r) in self.float_bound.items()},  # fmt: skip
            "ok": self.ok,
        }

    def format(self) -> str:
        """The report as ``designer verify`` prints it."""
        lines = [
            f"verify {self.name} ({self.target}, {self.precision}): {self.samples} samples in "
            f"{len(self.sequences)} sequences",
            f"  compiler {self.compiler}; sequences {', '.join(self.sequences)}",
            f"  {'output':<8} {'C-Python abs':>13} {'rel':>9} {'rel(norm)':>9}   {'C-model abs':>12} {'rel(norm)':>9}",
        ]
        for r in self.rows:
            lines.append(
                f"  {r.output:<8} {r.cpy_abs:13.3g} {r.cpy_rel:9.3g} {r.cpy_rel_norm:9.3g}   {r.cmodel_abs:12.3g} "
                f"{r.cmodel_rel:9.3g}"
            )
        if self.nonfinite:
            lines.append(f"  NON-FINITE outputs on edge cases: {', '.join(self.nonfinite)}")
        else:
            lines.append("  every output finite for e2 = 0, -0, +-1e-300, subnormal e2 and NaN/inf inputs")
        if self.mismatched_nonfinite:
            lines.append(f"  non-finite values differ between C and Python: {', '.join(self.mismatched_nonfinite)}")
        if self.decision_samples:
            lines.append(f"  {self.decision_samples} samples at a decision boundary within rounding (sign, saturation): "
                         f"left out of the model comparison ({100 * self.decision_fraction:.2g} %, at most "
                         f"{100 * MAX_DECISION_FRACTION:g} %)")  # fmt: skip
        if self.nominal_faults:
            lines.append("  FAULTS on finite inputs within input_max (the controller computes no u there): "
                         + "; ".join(self.nominal_faults))  # fmt: skip
        if self.params_mismatch:
            lines.append(f"  params_default differs from the spec in: {', '.join(self.params_mismatch)}")
        if self.helper_mismatch:
            lines.append(f"  math helpers differ from the reference: {'; '.join(self.helper_mismatch)}")
        verdict = "PASS" if self.ok else "FAIL"
        if self.precision == "float32":
            lines.append("  float32, one step at a time from the reference's state: |C - Python| against the derived bound"
                         " (' = next state):")  # fmt: skip
            for o, (d, b, r) in self.float_bound.items():
                lines.append(f"  {o:<8} max |diff| {d:10.3g}   max bound {b:10.3g}   max |diff|/bound {r:8.3g}")
            lines.append(
                f"{verdict}: float32 C within its derived bound (max ratio {self.max_bound_ratio:.3g} <= 1); "
                f"Python vs model max rel {self.max_cmodel_rel:.3g} (bound {REL_BOUND:g})"
            )
            return "\n".join(lines)
        exact = self.target in ("host", "sanitize")
        lines.append(
            f"{verdict}: C vs Python max rel {self.max_cpy_rel:.3g}{' (must be 0: the same libm)' if exact else ''}, "
            f"C vs model max rel {self.max_cmodel_rel:.3g} (bound {REL_BOUND:g})"
        )
        return "\n".join(lines)
