"""Registry of control laws: spec ``controller.law`` -> law object."""

from .ntsm_ude import LAW as _ntsm_ude

LAWS = {law.key: law for law in (_ntsm_ude,)}
