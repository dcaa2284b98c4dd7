"""The paper's studies, judged on a design: its claims (:mod:`.claims`), the rig's switch-off
experiment decomposed (:mod:`.switch_off`) and the sensing path designed (:mod:`.sensing`).

They sit above the simulation and the sweep: each one is a question about the paper asked of
the general machinery below, never a part of it.
"""
