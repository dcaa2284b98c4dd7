"""sympy vocabulary: the nodes the laws are written in, the function catalogue, the names of the
generated interface, the estimator filters, linear-system facts and sign-branch proofs."""

from .nodes import (Bounded, Cbrt, Clamp, Finite, Positive, Select, Sig, Step, is_identically_zero, positive, real, rpow,
                    sign_cases)  # fmt: skip

__all__ = ["Sig", "Clamp", "Select", "Finite", "Bounded", "Positive", "Step", "Cbrt", "rpow", "real", "positive", "sign_cases",
           "is_identically_zero"]  # fmt: skip
