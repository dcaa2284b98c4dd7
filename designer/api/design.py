"""The Python API: a design spec as an object, for notebooks and scripts.

::

    import designer

    d = designer.load("examples/paper_sim.toml")   # a path, a pathlib.Path or TOML text
    print(d.check())                                # the checks, as ``designer check`` prints them
    d2 = d.with_params(rho=200.0, T=0.03)           # a new spec (new text, new hash)
    tfs = d2.transfer_functions()                   # python-control systems, named signals
    res = d2.simulate(compare="all")                # time series as numpy arrays, and metrics
    res["ntsm_ude"].x, res.metrics["fosm"]["l2"]
    out = d2.generate("out/paper_sim")              # what ``designer generate`` writes
    assert designer.verify(out).ok                  # what ``designer verify`` checks

A :class:`Design` is immutable and always what its TOML text says: :meth:`Design.with_params`
edits the text and reads it again through the one spec reader, so the generated files and the
manifest quote the text (and hash) the design came from.  The command line and this API run the
same pipeline (:func:`designer.build.build`, :func:`designer.sim.simulate`,
:func:`designer.analysis.analyze`, :func:`designer.verification.verify`).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from collections.abc import Callable, KeysView
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import control as ct
import numpy as np
import sympy as sp

from ..analysis import analyze as _analyze
from ..analysis import applies_to, not_applicable, write_plots
from ..analysis.core import AnalysisResult
from ..analysis.transfer import OUTPUTS as LOOP_OUTPUTS
from ..analysis.transfer import error_tf, estimator_tf, filter_tf, linear_loop
from ..app import run_spec
from ..app.generate import generate
from ..build import Build, build, require_source
from ..checks import CheckResult, format_results, worst
from ..errors import DesignerError, printable
from ..export import export_fmu as _export_fmu
from ..fit import fit as _fit
from ..fit import fit_files, parse_columns, read_log
from ..fit import public as _fit_public
from ..laws import style
from ..model import Model, build_model, law_model
from ..sim import simulate as _simulate
from ..sim.tuned import load_tuned
from ..spec import Spec, load_spec, parse_spec
from ..spec.edit import edited_text
from ..studies.claims import claims as _claims
from ..sweep import sweep as _sweep
from ..sweep import write_sweep
from ..tune import DEFAULT_BUDGET, TuneResult
from ..tune import tune as _tune
from ..verification import VerifyReport
from ..util.files import write_files
from ..verification import verify as _verify

if TYPE_CHECKING:  # pragma: no cover - optional: only to_dataframe() needs pandas
    import pandas

__all__ = ["CheckResults", "Design", "LawExpressions", "LawRun", "SimulationResult", "load", "verify"]

#: the columns every :class:`LawRun` has as attributes
_SERIES = ("t", "x", "y", "u", "sigma", "w", "w_hat", "e1", "e2", "xd")


def load(source, *, origin: str | None = None) -> Design:
    """Read a design spec.

    Parameters
    ----------
    source : str, pathlib.Path, bytes or designer.spec.Spec
        A path to a spec file (``"-"``: standard input), TOML text (a string holding a newline,
        or an ``=`` and naming no existing file), the bytes of a spec, or a spec already read.
    origin : str, optional
        What the design's messages call its source (default: the path, or ``"<text>"``).

    Returns
    -------
    Design
        The validated design.

    Raises
    ------
    designer.errors.SpecError
        The spec is missing, unreadable or invalid; ``.key`` names the offending key.

    Examples
    --------
    >>> d = designer.load("examples/paper_sim.toml")          # doctest: +SKIP
    >>> d = designer.load('name = "t"\\nsample_time = 1e-4\\n...')  # doctest: +SKIP
    """
    if isinstance(source, Design):
        return source
    if isinstance(source, Spec):
        return Design(source)
    if isinstance(source, (bytes, bytearray)):
        return Design(parse_spec(bytes(source), origin=origin or "<bytes>"))
    if isinstance(source, os.PathLike):
        spec = load_spec(source)
    elif isinstance(source, str):
        if "\n" in source or ("=" in source and not os.path.exists(source)):
            return Design(parse_spec(source.encode("utf-8"), origin=origin or "<text>"))
        spec = load_spec(source)
    else:
        raise TypeError(f"load() takes a path, TOML text or bytes, not {type(source).__name__}")
    if origin is not None:
        spec = parse_spec(spec.source.encode("utf-8"), origin=origin)
    return Design(spec)


def verify(out_dir, target: str = "host") -> VerifyReport:
    """Verify a generated directory: the C compiled and run against the Python reference and the
    model (what ``designer verify DIR`` does).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        A directory :meth:`Design.generate` (or ``designer generate``) wrote.
    target : {"host", "ppc", "armhf", "sanitize"}, optional
        ``"host"`` (default) loads the C with ctypes; ``"ppc"`` and ``"armhf"`` run it
        cross-compiled under qemu-user; ``"sanitize"`` in an ASan+UBSan build.

    Returns
    -------
    designer.verification.VerifyReport
        ``.ok`` is the verdict, ``.format()`` the text report, ``.as_dict()`` the JSON one.

    Raises
    ------
    designer.errors.DesignerError
        The directory is not what ``generate`` wrote (an edited or stale file), or a tool is
        missing.
    """
    with _quiet():
        return _verify(out_dir, target=target)


@contextmanager
def _quiet():
    """numpy's RuntimeWarnings (overflow, invalid value) on the extreme inputs the checks and verify
    probe on purpose are not the user's business -- the results grade what was found -- as on
    the command line; ``DESIGNER_DEBUG=1`` shows them."""
    with warnings.catch_warnings():
        if not os.environ.get("DESIGNER_DEBUG"):
            warnings.simplefilter("ignore", RuntimeWarning)
        yield


# --------------------------------------------------------------------------- the law's expressions
class LawExpressions:
    """The controller's continuous-time expressions, as sympy objects.

    Every expression is written in the controller's inputs (:attr:`inputs`: ``x, y, xd, xd_dot,
    xd_ddot, ude_enable``), its states (:attr:`states`) and its run-time parameters
    (:attr:`params`, kept as symbols; :meth:`numeric` substitutes the spec's values).  The
    custom nodes (``Sig``, ``Clamp``, ``Select``, ...) print for ``sympy.lambdify`` with the
    ``"numpy"`` and ``"math"`` modules (and rewrite with ``expr.rewrite(sympy.Piecewise)``).

    Parameters
    ----------
    model : designer.model.Model
        The symbolic model of the design.
    """

    def __init__(self, model: Model):
        self._model = model
        self.title: str = model.parts.title
        #: the controller's inputs, in the order of the generated step
        self.inputs: tuple = tuple(i.symbol for i in model.inputs)
        #: the states of the controller (the law's, then a differentiator's), in order
        self.states: tuple = tuple(st.symbol for st in model.states)
        #: ``{symbol: value}`` of every run-time parameter at the spec's values
        self.params: dict = {p.symbol: p.value for p in model.params}
        #: the arguments :meth:`lambdify` takes by default: the inputs, then the states
        self.args: tuple = self.inputs + self.states

    def signal(self, name: str) -> sp.Expr:
        """The model's signal ``name`` expanded down to inputs, states and parameters.

        Parameters
        ----------
        name : str
            A signal of the model: ``"sigma"``, ``"tau"``, ``"u"``, ``"u_raw"``, ``"w_hat"``,
            ``"e1"``, ``"e2"`` or one of the law's own (``"u_eq"``, ``"u_n"``, ...).

        Returns
        -------
        sympy.Expr
        """
        try:
            return self._model.expand(self._model.signal(name).symbol)
        except KeyError:
            names = ", ".join(s.name for s in self._model.signals)
            raise KeyError(f"{name!r} is not a signal of this design (one of {names})") from None

    @property
    def sigma(self) -> sp.Expr:
        """The sliding variable sigma (0 for a law without one)."""
        return self.signal("sigma")

    @property
    def tau(self) -> sp.Expr:
        """The virtual control tau of eq. (3) (before the compensation and saturation)."""
        return self.signal("tau")

    @property
    def u(self) -> sp.Expr:
        """The command u: the compensation (2) of tau, saturated to [u_min, u_max] with an [actuator]."""
        return self.signal("u")

    @property
    def w_hat(self) -> sp.Expr:
        """The disturbance estimate w_hat (0 for a law without an estimator)."""
        return self.signal("w_hat")

    @property
    def estimator(self) -> dict:
        """``{state name: rate}``: the continuous-time rate of each of the law's states (for
        ntsm_ude the UDE filter states ``zf0, zf1, ...``; the generated code steps them by forward
        Euler at Ts).  Empty for a law without states."""
        m = self._model
        return {st.name: m.expand(st.rate) for st in m.parts.states if st.rate is not None}

    def numeric(self, expr) -> sp.Expr:
        """``expr`` at the spec's parameter values.

        Parameters
        ----------
        expr : sympy.Expr or str
            An expression, or the name of a signal (:meth:`signal`).

        Returns
        -------
        sympy.Expr
            In the inputs and the states only.
        """
        if isinstance(expr, str):
            expr = self.signal(expr)
        return sp.sympify(expr).xreplace(self.params)

    def lambdify(self, exprs, modules="numpy", args=None) -> Callable:
        """A Python function of ``exprs`` at the spec's parameter values (``sympy.lambdify``).

        Parameters
        ----------
        exprs : sympy.Expr, str or list of them
            Expressions or signal names (``"sigma"``, ``"u"``, ...).
        modules : str or list, optional
            ``sympy.lambdify``'s modules: ``"numpy"`` (default, vectorised) or ``"math"``.
        args : sequence of sympy.Symbol, optional
            The function's arguments (default :attr:`args`: the inputs, then the states).

        Returns
        -------
        callable
            ``f(x, y, xd, xd_dot, xd_ddot, ude_enable, *states)`` by default.
        """
        single = not isinstance(exprs, (list, tuple))
        items = [self.numeric(e) for e in ([exprs] if single else exprs)]
        return sp.lambdify(tuple(args) if args is not None else self.args, items[0] if single else items, modules)

    def __repr__(self):
        return f"LawExpressions({self.title!r})"


# --------------------------------------------------------------------------- check results
class CheckResults(list):
    """The results of the design's checks: a list of :class:`designer.checks.CheckResult`
    (each with ``.id``, ``.status``, ``.severity``, ``.message``, ``.title``, ``.data``).

    Indexing with a string finds a result by its id (``results["l.sim"]``); ``str()`` is the
    report ``designer check`` prints.

    Parameters
    ----------
    results : list of designer.checks.CheckResult
    model : designer.model.Model
        The design the results are of (for the report's heading).
    """

    def __init__(self, results, model: Model):
        super().__init__(results)
        self._model = model

    def __getitem__(self, key):
        if isinstance(key, str):
            for r in self:
                if r.id == key:
                    return r
            raise KeyError(f"no check {key!r} (ids: {', '.join(r.id for r in self)})")
        return super().__getitem__(key)

    @property
    def ok(self) -> bool:
        """No check found an error (``generate`` would write the files)."""
        return self.worst != "error"

    @property
    def worst(self) -> str:
        """The most severe severity: ``"pass"``, ``"warning"`` or ``"error"``."""
        return worst(self)

    @property
    def errors(self) -> list[CheckResult]:
        """The results of severity ``error``."""
        return [r for r in self if r.severity == "error"]

    @property
    def warnings(self) -> list[CheckResult]:
        """The results of severity ``warning``."""
        return [r for r in self if r.severity == "warning"]

    def __str__(self):
        return format_results(self._model, self) if len(self) else "no checks"

    def __repr__(self):
        counts = {s: sum(r.severity == s for r in self) for s in ("pass", "warning", "error")}
        return f"<CheckResults of {self._model.spec.name}: {counts['pass']} pass, {counts['warning']} warning, " \
               f"{counts['error']} error>"  # fmt: skip

    def _repr_pretty_(self, p, cycle):  # IPython
        p.text(str(self))


# --------------------------------------------------------------------------- simulation results
class LawRun:
    """One law's closed-loop run: every logged column as a numpy array, and its metrics.

    The documented columns are attributes (``t, x, y, u, sigma, w, w_hat, e1, e2, xd``); every
    column of the log is an item (``run["u_plant"]``; :attr:`columns` lists them).

    Parameters
    ----------
    key : str
        The variant's key (``"ntsm_ude"``, ``"fosm"``, ...).
    columns : sequence of str
        The names of the log's columns.
    log : numpy.ndarray
        One row per sample, one column per name.
    metrics : dict
        The run's metrics (``l2``, ``energy``, ``settling_time``, ...).
    """

    def __init__(self, key: str, columns, log: np.ndarray, metrics: dict):
        self.key = key
        self.label, self.colour, self.linestyle = style(key)
        self.columns: tuple = tuple(columns)
        self.log = log
        self.metrics = metrics
        self._col = {c: i for i, c in enumerate(self.columns)}

    def __getitem__(self, column: str) -> np.ndarray:
        try:
            return self.log[:, self._col[column]]
        except KeyError:
            raise KeyError(f"no column {column!r} (one of {', '.join(self.columns)})") from None

    def __getattr__(self, name):
        if name in _SERIES:
            return self[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(_SERIES))

    def __len__(self):
        return len(self.log)

    def to_dataframe(self) -> pandas.DataFrame:
        """The run as a pandas ``DataFrame``, one column per logged signal.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed.
        """
        pd = _pandas()
        return pd.DataFrame(self.log, columns=list(self.columns))

    def __repr__(self):
        return f"<LawRun {self.key}: {len(self)} samples, columns {', '.join(self.columns)}>"


class SimulationResult:
    """The closed-loop runs of a simulation, by law: ``result["ntsm_ude"]`` (a :class:`LawRun`).

    Parameters
    ----------
    runs : dict
        Variant key -> :class:`LawRun`, the spec's own law first.
    doc : dict
        The metrics document ``designer simulate`` writes as ``metrics.json``.
    out : pathlib.Path or None
        Where the figures and ``metrics.json`` were written (None: nowhere kept).
    """

    def __init__(self, runs: dict, doc: dict, out: Path | None):
        #: variant key -> :class:`LawRun`, the spec's own law first
        self.laws: dict = dict(runs)
        #: the metrics document (``metrics.json``)
        self.doc = doc
        #: the directory of the figures and ``metrics.json``, or None
        self.out = out

    @property
    def main(self) -> LawRun:
        """The run of the spec's own law."""
        return next(iter(self.laws.values()))

    @property
    def t(self) -> np.ndarray:
        """The sample times of the spec's own law's run, s."""
        return self.main.t

    @property
    def metrics(self) -> dict:
        """``{law key: metrics}``: l2, energy, max_abs_u, tv_u_per_s, settling_time, ... per law
        (the definitions are in ``doc["definitions"]``)."""
        return self.doc["laws"]

    def __getitem__(self, key: str) -> LawRun:
        try:
            return self.laws[key]
        except KeyError:
            raise KeyError(f"no law {key!r} in this simulation (one of {', '.join(self.laws)})") from None

    def __iter__(self):
        return iter(self.laws)

    def __len__(self):
        return len(self.laws)

    def keys(self) -> KeysView:
        """The variant keys, the spec's own law first.

        Returns
        -------
        dict_keys of str
        """
        return self.laws.keys()

    def to_dataframe(self) -> pandas.DataFrame:
        """Every run as one long pandas ``DataFrame``: a ``law`` column and one column per signal
        (laws with other columns are filled with NaN).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed.
        """
        pd = _pandas()
        frames = []
        for key, run in self.laws.items():
            f = run.to_dataframe()
            f.insert(0, "law", key)
            frames.append(f)
        return pd.concat(frames, ignore_index=True)

    def __repr__(self):
        return f"<SimulationResult: {', '.join(f'{k} ({len(r)} samples)' for k, r in self.laws.items())}>"


def _pandas():
    try:
        import pandas  # optional: only to_dataframe() needs it
    except ImportError:
        raise ImportError("to_dataframe() needs pandas (pip install pandas); the arrays are in .log and the "
                          "attributes") from None  # fmt: skip
    return pandas


# --------------------------------------------------------------------------- the design
class Design:
    """A validated design spec and what can be done with it.

    Make one with :func:`load`; a design is what its TOML text (:attr:`source`) says, and never
    changes -- :meth:`with_params` returns a new one.

    Parameters
    ----------
    spec : designer.spec.Spec
        A spec read by the spec reader (:func:`designer.spec.load_spec`, ``parse_spec``).

    Raises
    ------
    designer.errors.DesignerError
        ``spec``'s fields disagree with its source text (see :func:`designer.build.require_source`).
    """

    def __init__(self, spec: Spec):
        self._spec = require_source(spec)
        self._model: Model | None = None
        self._law: LawExpressions | None = None
        self._build: Build | None = None

    # ---- what it is
    @property
    def spec(self) -> Spec:
        """The validated spec (:class:`designer.spec.Spec`)."""
        return self._spec

    @property
    def name(self) -> str:
        """The spec's ``name``: the generated files' prefix."""
        return self._spec.name

    @property
    def source(self) -> str:
        """The spec's TOML text: what the manifest and every generated file quote."""
        return self._spec.source

    @property
    def sha256(self) -> str:
        """SHA-256 of :attr:`source` (UTF-8)."""
        return self._spec.sha256

    @property
    def origin(self) -> str:
        """Where the spec came from (a path, ``"<text>"``, or the design it was derived from)."""
        return self._spec.origin

    @property
    def model(self) -> Model:
        """The symbolic model of the controller (:class:`designer.model.Model`)."""
        if self._model is None:
            self._model = build_model(self._spec)
        return self._model

    @property
    def parameters(self) -> dict:
        """``{name: value}`` of the generated controller's run-time parameters (``Ts``, the gains,
        the actuator limits, the plant parameters, ...)."""
        return {p.name: p.value for p in self.model.params}

    @property
    def law(self) -> LawExpressions:
        """The law's expressions (``.sigma``, ``.tau``, ``.u``, ``.estimator``) as sympy objects."""
        if self._law is None:
            self._law = LawExpressions(self.model)
        return self._law

    def __repr__(self):
        return f"<Design {self.name!r}: {self._spec.law}, Ts = {self._spec.sample_time:g} s, sha256 {self.sha256[:12]}>"

    # ---- new designs
    def with_params(self, **changes) -> Design:
        """A new design with some values of the spec changed.

        The spec's TOML document is changed and written back to text (comments are not kept; a
        header says what the text was derived from), then read again through the spec reader, so
        the new design is validated as a file would be and has its own source text and hash.

        Parameters
        ----------
        **changes
            ``name=value``: a bare name is a gain or a key of ``[controller]`` (``rho``, ``p``,
            ``estimator``), a filter setting (``T``, ``k``, ``order``), a gain of a custom law, a
            plant parameter (``[plant.params]``) or a top-level key (``sample_time``); a dotted
            key names any key of the spec, e.g. ``**{"simulation.duration": 5.0}``.  ``None``
            removes the key.

        Returns
        -------
        Design
            The new design (this one when ``changes`` is empty).

        Raises
        ------
        designer.errors.SpecError
            A name is unknown or names keys in more than one table (``.key`` is the name), or the
            changed spec is invalid (``.key`` names the offending key).
        """
        if not changes:
            return self
        said = ", ".join(f"{k} = {v!r}" for k, v in changes.items())
        header = printable(f"designer: derived from {self.origin} (sha256 {self.sha256[:16]}) with {said}")
        text = edited_text(self.source, changes, header)
        return Design(parse_spec(text.encode("utf-8"), origin=f"{self.origin} with {said}"))

    # ---- the pipeline
    def _built(self) -> Build:
        if self._build is None:
            with _quiet():
                self._build = build(self._spec)
            self._model = self._build.model
        return self._build

    def check(self) -> CheckResults:
        """Run every check of the design (what ``designer check`` runs).

        Returns
        -------
        CheckResults
            A list of results with ``.id``, ``.status``, ``.severity``, ``.message``; ``.ok``
            is True when no check found an error.
        """
        b = self._built()
        return CheckResults(b.checks, b.model)

    def generate(self, out) -> Path:
        """Check the design and write its files (what ``designer generate SPEC --out DIR`` writes):
        ``<name>.h``, ``<name>.c``, ``<name>_ref.py``, with ``[io]`` the ISR, with ``[export] fmu``
        the FMUs, and ``manifest.json`` last.

        Parameters
        ----------
        out : str or pathlib.Path
            The output directory (created if missing; files of an earlier design of the same
            name that this one lacks are removed).

        Returns
        -------
        pathlib.Path
            The output directory.

        Raises
        ------
        designer.errors.DesignerError
            A check found an error (nothing is written), or the directory cannot be written.
        """
        done = generate(self._spec, out, built=self._built())
        if not done.written:
            if not done.build.ok:
                errs = "; ".join(f"({r.id}) {r.title}: {r.message}" for r in done.build.checks if r.severity == "error")
            else:
                errs = done.report.format()
            raise DesignerError(f"{self.name}: {done.refused}, nothing written to {out}: {errs}")
        return done.out

    def transfer_functions(self) -> dict:
        """The design's linear systems as python-control objects with named signals.

        Keys: ``"Gf"`` (the filter, w -> w_hat under the sliding dynamics (10)), ``"E"``
        (``1 - Gf``, w -> w_tilde, the estimation error of (22)/(25)), ``"estimator"`` (sigma ->
        u_n, eq. (14)/(23)/(26); the paper's estimator only), ``"plant"`` (the error dynamics
        (4): tau -> e1, e2), ``"controller"`` (e1, e2 -> tau), ``"loop"`` (the loop broken at the
        plant input, ``L = -K P``: tau_in -> tau_loop; negative unity feedback closes it),
        ``"loop_sampled"`` (the same with the zero-order-hold plant, the Euler-stepped controller
        and the one-sample computation delay, discrete at Ts) and ``"closed_loop"`` (w -> e1, e2,
        sigma, w_hat, u_n, tau).  For p != q the loop systems are the frozen linearisation of
        :mod:`designer.analysis.transfer` (not a stability proof).

        Returns
        -------
        dict
            Name -> ``control.TransferFunction`` or ``control.StateSpace``.

        Raises
        ------
        designer.errors.DesignerError
            The law is not ntsm_ude (the systems are those of its filter and estimator).
        """
        spec = self._spec
        if spec.law != "ntsm_ude":
            raise DesignerError(f"transfer functions are defined for the ntsm_ude law (its filter Gf and estimator), "
                                f"not {spec.law!r}")  # fmt: skip
        lm = law_model(spec) if spec.differentiator is not None else self.model
        out = {
            "Gf": ct.tf(filter_tf(lm), inputs=["w"], outputs=["w_hat"], name="Gf"),
            "E": ct.tf(error_tf(lm), inputs=["w"], outputs=["w_tilde"], name="E"),
        }
        if applies_to(spec):
            out["estimator"] = ct.tf(estimator_tf(lm), inputs=["sigma"], outputs=["u_n"], name="estimator")
        L = linear_loop(lm)
        states = L.names[2:]
        out["plant"] = ct.ss(L.plant(), inputs=["tau"], outputs=["e1", "e2"], states=["e1", "e2"], name="plant")
        out["controller"] = ct.ss(L.controller(), inputs=["e1", "e2"], outputs=["tau"], states=states,
                                  name="controller")  # fmt: skip
        out["loop"] = ct.ss(L.loop(), inputs=["tau_in"], outputs=["tau_loop"], name="loop")
        out["loop_sampled"] = ct.ss(L.loop_sampled(delay=True), inputs=["tau_in"], outputs=["tau_loop"],
                                    name="loop_sampled")  # fmt: skip
        C = np.vstack([L.out[k] for k in LOOP_OUTPUTS])
        out["closed_loop"] = ct.ss(L.A, L.Bw, C, np.zeros((len(LOOP_OUTPUTS), 1)), inputs=["w"],
                                   outputs=list(LOOP_OUTPUTS), states=L.names, name="closed_loop")  # fmt: skip
        return out

    def simulate(self, compare=None, *, out=None, figures: bool | None = None, reference: bool = False,
                 python_check: bool = False, checks: bool = False) -> SimulationResult:
        """Simulate the ``[simulation]`` scenario in closed loop (what ``designer simulate`` runs).

        Parameters
        ----------
        compare : None, "all" or list of str, optional
            None: the spec's own law; ``"all"``: every law of the comparison (six laws and both
            estimators); a list of variant keys (``"fosm"``, ``"ntsmc"``, ``"pid"``, ``"ftsmc"``,
            ``"cftc"``, ``"ntsm_ude"``, ``"ntsm_ude_classical"``): the spec's law and those.
        out : str or pathlib.Path, optional
            Where to write the figures, ``metrics.json`` and each loop's sources; by default a
            temporary directory, removed afterwards.
        figures : bool, optional
            Draw Figures 1-10 into ``out`` (default: when ``out`` is given).
        reference : bool, optional
            Also run the RK4 reference of every loop (the metrics' ``discretisation``).
        python_check : bool, optional
            Also cross-check the main loop against the Python reference (``doc["engine"]``).
        checks : bool, optional
            Also run every simulated law's checks (their severities in the metrics).

        Returns
        -------
        SimulationResult
            ``result[key]`` is a :class:`LawRun` (``.t``, ``.x``, ``.y``, ``.u``, ``.sigma``,
            ``.w``, ``.w_hat``, ... as numpy arrays); ``result.metrics[key]`` its metrics.

        Raises
        ------
        designer.errors.DesignerError
            The spec has no ``[simulation]``.
        ValueError
            ``compare`` names no law of the comparison.
        """
        if compare is None:
            which = False
        elif isinstance(compare, str):
            if compare != "all":
                raise ValueError(f"compare must be None, 'all' or a list of law keys, got {compare!r}")
            which = True
        else:
            which = list(compare)
        draw = out is not None if figures is None else bool(figures)
        logs: dict = {}
        with tempfile.TemporaryDirectory(prefix="designer-sim-") as tmp, _quiet():
            where = Path(out) if out is not None else Path(tmp)
            doc = _simulate(self._spec, compare_all=which, out_dir=where, python_check=python_check,
                            reference=reference, progress=False, figures_on=draw, checks=checks, logs=logs)  # fmt: skip
        runs = {key: LawRun(key, cols, log, doc["laws"][key]) for key, (cols, log) in logs.items()}
        return SimulationResult(runs, doc, Path(out) if out is not None else None)

    def analyze(self, *, measure: bool = True, grid_points: int | None = None, out=None) -> AnalysisResult:
        """The frequency-response, margin, (T, k) and limit-cycle analysis (``designer analyze``).

        Parameters
        ----------
        measure : bool, optional
            Also measure on the nonlinear sampled loop: the describing-function comparison, the
            measured margins and (T, k) map (default, as ``designer analyze``; tens of seconds).
            False gives the linear figures, the (T, k) map and the claims in about a second.
        grid_points : int, optional
            Points per axis of the (T, k) map (default ``[analysis] grid_points``).
        out : str or pathlib.Path, optional
            Also write the figures and ``analysis.json`` there.

        Returns
        -------
        designer.analysis.core.AnalysisResult
            A dict of JSON-ready values (``bandwidth_rad_s``, ``gain_margin``, ``tk_map``, ...);
            ``.context`` holds the python-control systems.

        Raises
        ------
        designer.errors.DesignerError
            The law is not ntsm_ude with the paper's estimator.
        """
        spec = self._spec
        if not applies_to(spec):
            raise DesignerError(not_applicable(spec))
        with _quiet():
            result = _analyze(self.model, simulate=measure, grid_points=grid_points)
            if out is not None:
                write_plots(result, out)
        return result

    def tune(self, law: str | None = None, *, budget: int = DEFAULT_BUDGET, seed: int | None = None,
             workers: int | None = 1, scheduler: str | None = None, out=None, progress: bool = False) -> TuneResult:
        """Search the law's gains for the ``[tune]`` objective (what ``designer tune`` runs).

        Parameters
        ----------
        law : str, optional
            A law of the comparison (``"fosm"``, ``"pid"``, ``"ntsm_ude_classical"``, ...), ``"all"``,
            or None for the spec's own law.
        budget : int, optional
            Evaluations per law; the first is the law's own gains.
        seed : int, optional
            Of the sampler and the ``[uncertainty]`` draws (default ``[simulation] seed``); the same
            seed gives the same gains at any number of workers.
        workers : int, optional
            1 (default): in this process; more: a local Dask cluster of that many processes.
        scheduler : str, optional
            An existing Dask scheduler's address instead.
        out : str or pathlib.Path, optional
            Also write ``tune.json``, ``<law>.toml`` of each feasible law and the Pareto figure there.
        progress : bool, optional
            Progress on stderr.

        Returns
        -------
        designer.tune.TuneResult
            ``.doc`` is tune.json; ``.specs[law]`` each tuned spec (load it with
            ``Design(result.specs[law])``), ``.gains(law)`` its tuned gains, ``.feasible`` the laws
            with a design that passes ``check``.

        Raises
        ------
        designer.errors.SpecError
            The spec has no ``[simulation]``, or ``law``, ``budget`` or ``workers`` is invalid.
        """
        with _quiet():
            result = _tune(self._spec, law=law, budget=budget, seed=seed, workers=workers, scheduler=scheduler,
                           progress=progress)  # fmt: skip
        if out is not None:
            result.write(out)
        return result

    def claims(self, *, tuned=None) -> dict:
        """The paper's claims judged on this design (what ``designer claims`` prints).

        Parameters
        ----------
        tuned : str or pathlib.Path, optional
            A directory ``designer tune`` (or :meth:`tune` with ``out``) wrote: the comparison
            claims are then judged on every law's tuned gains.

        Returns
        -------
        dict
            ``{"claims": [{"id", "text", "verdict", "evidence"}, ...], ...}``: each verdict one of
            ``verified``, ``refuted``, ``conditional``, ``inconclusive``, ``not_checkable``.
        """
        with _quiet():
            return _claims(self._spec, tuned=load_tuned(tuned, self._spec) if tuned is not None else None)

    def sweep(self, samples: int = 0, *, seed: int | None = None, compare=None, grid=(), workers: int | None = 1,
              scheduler: str | None = None, sensitivity: str | None = None, out=None) -> dict:
        """Monte Carlo over ``[uncertainty]`` and gain grids (what ``designer sweep`` runs).

        Parameters
        ----------
        samples : int, optional
            Draws from ``[uncertainty]`` (with ``sensitivity``: Saltelli's base sample or the
            number of Morris trajectories).
        seed : int, optional
            Of the draws (default ``[simulation] seed``).
        compare : None, "all" or list of str, optional
            As :meth:`simulate`: the other laws of the comparison on the same draws.
        grid : sequence of str, optional
            ``"NAME=LO:HI:POINTS"`` grids over the law's run-time gains.
        workers : int, optional
            1 (default): in this process; more: a local Dask cluster of that many processes.
        scheduler : str, optional
            An existing Dask scheduler's address instead.
        sensitivity : {"sobol", "morris"}, optional
            Sensitivity indices of every metric instead of plain Monte Carlo (SALib).
        out : str or pathlib.Path, optional
            Also write ``sweep.json``, the per-run table and the figures there.

        Returns
        -------
        dict
            ``sweep.json``'s document (with the per-run ``rows``).
        """
        which = compare == "all" if isinstance(compare, str) or compare is None else list(compare)
        if isinstance(compare, str) and compare != "all":
            raise ValueError(f"compare must be None, 'all' or a list of law keys, got {compare!r}")
        with _quiet():
            doc = _sweep(self._spec, samples, seed=seed, compare_all=which, grid=tuple(grid), workers=workers,
                         scheduler=scheduler, progress=False, sensitivity_method=sensitivity)  # fmt: skip
            if out is not None:
                write_sweep(doc, out)
        return doc

    def fit(self, data=None, *, params=None, columns=None, bounds: dict | None = None, fit_initial: bool = False,
            starts: int = 1, out=None) -> dict:
        """Fit the plant's parameters to a rig log or to ``[fit.targets]`` (what ``designer fit`` runs).

        Parameters
        ----------
        data : str or pathlib.Path, optional
            A CSV or Parquet log (without: the spec's ``[fit.targets]``).
        params : str or sequence of str, optional
            The parameters to fit (``"mass,beta"`` or a list; default ``[fit] params``, ...).
        columns : dict or str, optional
            The log's column of each signal (``{"x": "pos"}`` or ``"x=pos,t=time"``).
        bounds : dict, optional
            ``{name: (lo, hi)}``.
        fit_initial : bool, optional
            Also fit the initial velocity.
        starts : int, optional
            Starts of the solver.
        out : str or pathlib.Path, optional
            Also write the calibrated spec, ``fit.json`` and the figures there.

        Returns
        -------
        dict
            ``fit.json``'s document: ``params`` (value, bounds, std_error, interval_95,
            identifiable), ``correlation``, ``residual_rms``, ...; the calibrated spec is the file
            ``calibrated_spec`` names in ``out``.
        """
        mapping = parse_columns(columns) if isinstance(columns, str) or columns is None else dict(columns)
        with _quiet():
            log = read_log(data, mapping) if data is not None else None
            doc = _fit(self._spec, log, params=params, bounds=bounds, fit_initial=fit_initial, starts=starts)
            if out is not None:
                write_files(fit_files(doc), out, last="fit.json")
        return _fit_public(doc)

    def export_fmu(self, path, fmi: int = 2, *, closed_loop: bool = False) -> Path:
        """The verified controller as an FMI co-simulation FMU at ``path`` (``designer export fmu``
        of a directory :meth:`generate` writes; ``closed_loop``: with the plant, an SSP package).

        Parameters
        ----------
        path : str or pathlib.Path
            ``FILE.fmu`` (``FILE.ssp`` with ``closed_loop``).
        fmi : {2, 3}, optional
            FMI 2.0 (default) or 3.0.
        closed_loop : bool, optional

        Returns
        -------
        pathlib.Path
        """
        with tempfile.TemporaryDirectory(prefix="designer-fmu-") as tmp, _quiet():
            where = self.generate(Path(tmp) / self.name)
            return _export_fmu(where, int(fmi), path, closed_loop=closed_loop)

    def report(self, out, *, verbose: bool = False) -> Path:
        """The main job (``designer run``): check, generate, verify, simulate, analyze, claims and
        ``report.html`` into ``out/<name>/``; a design a check refuses gets its report too (verdict
        first, the failing checks' evidence), and no code.

        Parameters
        ----------
        out : str or pathlib.Path
            The output root (``designer run --out``).
        verbose : bool, optional
            The printed check lines in full (the output goes to this process's stdout).

        Returns
        -------
        pathlib.Path
            The report.
        """
        with _quiet():
            run_spec(self._spec, out, verbose=verbose, label=self.origin or self.name)
        return Path(out) / self.name / "report.html"

    def save(self, path) -> Path:
        """Write :attr:`source` to ``path`` (a spec file ``designer`` and :func:`load` read back).

        Parameters
        ----------
        path : str or pathlib.Path

        Returns
        -------
        pathlib.Path
        """
        p = Path(path)
        p.write_text(self.source, encoding="utf-8")
        return p
