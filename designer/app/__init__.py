"""The application: the one generate sequence, the main job, the report, the text summaries.

The main job and the report are imported when first used (PEP 562): ``designer generate`` loads
the generate sequence without the main job's simulation, analysis and figures (python-control,
scipy.signal and matplotlib are seconds of imports), so that generate after check of the same spec
is fast.  The generate sequence itself is imported here: its function has its module's name, and
the function must win."""

from importlib import import_module

from .generate import Generation, generate

__all__ = ["Generation", "generate", "run", "run_spec", "summary_table", "write_report"]

#: each public name -> the module of this package that defines it
_HOME = {"run": "job", "run_spec": "job", "summary_table": "job", "write_report": "report"}


def __getattr__(name):
    if name in _HOME:
        value = getattr(import_module(f".{_HOME[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
