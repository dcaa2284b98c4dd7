"""The package version: one place, below every layer (manifests and preambles quote it)."""

__version__ = "0.1.0"
