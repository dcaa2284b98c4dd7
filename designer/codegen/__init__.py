"""Backends: one per target language, each with its printer and its templates."""

from . import c, python

BACKENDS = {"c": c, "python": python}
