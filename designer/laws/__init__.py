"""Registry of control laws: spec ``controller.law`` -> law object (one module per law)."""

from .cftc import LAW as _cftc
from .fosm import LAW as _fosm
from .ftsmc import LAW as _ftsmc
from .ntsm_ude import LAW as _ntsm_ude
from .ntsmc import LAW as _ntsmc
from .pid import LAW as _pid

LAWS = {law.key: law for law in (_ntsm_ude, _fosm, _ntsmc, _pid, _ftsmc, _cftc)}
