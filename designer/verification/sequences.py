"""The input sequences every target is driven with (:mod:`designer.verification`, item 3): defined
in :mod:`designer.numeric.sequences`, where the checks run them too."""

from __future__ import annotations

from ..numeric.sequences import (
                                 EDGE_E1,
                                 EDGE_E2,
                                 MAX_CLOSED_LOOP_SAMPLES,
                                 STATE_FACTORS,
                                 Sequence,
                                 closed_loop_inputs,
                                 edge_inputs,
                                 fault_inputs,
                                 random_inputs,
                                 state_inputs,
                                 verify_sequences,
)

__all__ = ["Sequence", "verify_sequences", "closed_loop_inputs", "random_inputs", "fault_inputs", "edge_inputs",
           "state_inputs", "EDGE_E1", "EDGE_E2", "MAX_CLOSED_LOOP_SAMPLES", "STATE_FACTORS"]  # fmt: skip
