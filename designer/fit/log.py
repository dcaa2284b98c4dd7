"""A rig log for ``designer fit``: a CSV or Parquet table of the logged signals, read strictly.

The log is data, never code: every cell is read as a number (``float`` of the text, or the
Parquet column's numbers), and every refusal is a :class:`~designer.errors.SpecError` keyed by
the flag or the column (``--data``, ``--columns``, ``column x``), one line, exit 2.

Columns, by their default names (``--columns t=time,x=pos`` maps a default name to the log's):

``t``
    time, s: strictly increasing, uniformly spaced (within :data:`SPACING_TOLERANCE`);
``x``
    the measured position at t_k, m, in the controller's frame (required);
``u``
    the controller's command u[k], held over [t_k, t_k+1) -- present: the replay is open loop;
``xd``
    the reference x_d(t_k) -- without ``u`` the replay is the closed loop, on this reference;
``ude_enable``
    the estimator switch (1 on, 0 off): on at first and switched off at most once.

Other columns are kept (:attr:`Log.extra`) but not used.  Limits: :data:`MAX_LOG_BYTES` of
file, :data:`MAX_LOG_ROWS` rows and :data:`MAX_LOG_COLUMNS` columns -- the replay's cost grows
with the rows (docs/fit.md).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DesignerError, SpecError

__all__ = ["MAX_LOG_BYTES", "MAX_LOG_COLUMNS", "MAX_LOG_ROWS", "SIGNALS", "SPACING_TOLERANCE", "Log", "log_from_arrays",
           "parse_columns", "read_log"]

#: the signals ``fit`` reads, by default column name -> what it is
SIGNALS = {
    "t": "time, s",
    "x": "measured position, m (controller frame)",
    "u": "controller command u[k], held over [t_k, t_k+1)",
    "xd": "reference x_d(t_k)",
    "ude_enable": "estimator switch (1 on, 0 off)",
}
#: the largest log file read (a 20 s rig log at Ts = 1e-4 s with five columns is about 10 MB of CSV)
MAX_LOG_BYTES = 256 * 2**20
#: the most rows (samples) of a log: the replay runs every row at every evaluation
MAX_LOG_ROWS = 1_000_000
#: the most columns of a log
MAX_LOG_COLUMNS = 64
#: the largest relative deviation of a time step from the log's mean step
SPACING_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Log:
    """A log read by :func:`read_log`: uniformly sampled signals.

    Attributes
    ----------
    t, x : numpy.ndarray
        Time (s) and measured position (m), one entry per sample.
    u, xd, ude_enable : numpy.ndarray or None
        The command, the reference and the estimator switch, where logged.
    step : float
        The time step, s.
    source : str
        Where the log came from (the path, for the report).
    extra : tuple
        The names of the columns read but not used.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray | None = None
    xd: np.ndarray | None = None
    ude_enable: np.ndarray | None = None
    step: float = 0.0
    source: str = ""
    extra: tuple = field(default_factory=tuple)

    @property
    def rows(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """The span the samples cover: rows x step (the last sample's interval included)."""
        return self.rows * self.step

    @property
    def open_loop(self) -> bool:
        """The log has the command u: the replay drives the plant with it."""
        return self.u is not None

    def ude_off_at(self) -> float:
        """The time the estimator was switched off (inf: never, or no switch logged)."""
        if self.ude_enable is None:
            return math.inf
        off = np.flatnonzero(self.ude_enable == 0)
        return math.inf if len(off) == 0 else float(self.t[off[0]])


def parse_columns(text: str | None) -> dict:
    """``--columns t=time,x=pos``: ``{signal: column of the log}`` (every signal not named keeps
    its default name)."""
    mapping = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        name, sep, column = item.partition("=")
        name, column = name.strip(), column.strip()
        if not sep or not column:
            raise SpecError("--columns", f"{item!r}: write SIGNAL=COLUMN, e.g. t=time,x=pos")
        if name not in SIGNALS:
            raise SpecError("--columns", f"{name!r} is not a signal fit reads (one of {', '.join(SIGNALS)})")
        if name in mapping:
            raise SpecError("--columns", f"{name!r} is mapped twice")
        mapping[name] = column
    return mapping


def _read_csv(data: bytes, origin: str) -> dict:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SpecError("--data", f"{origin}: not UTF-8 text (byte {exc.start})") from None
    reader = csv.reader(io.StringIO(text))
    try:
        head = next(reader)
    except StopIteration:
        raise SpecError("--data", f"{origin}: empty file (a header row of column names is needed)") from None
    except csv.Error as exc:
        raise SpecError("--data", f"{origin}: not CSV ({exc})") from None
    head = [h.strip() for h in head]
    _check_head(head, origin)
    cols = [[] for _ in head]
    try:
        for line, row in enumerate(reader, start=2):
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != len(head):
                raise SpecError("--data", f"{origin} line {line}: {len(row)} fields, the header has {len(head)}")
            if line - 1 > MAX_LOG_ROWS:
                raise SpecError("--data", f"{origin}: more than {MAX_LOG_ROWS} rows")
            for j, cell in enumerate(row):
                try:
                    cols[j].append(float(cell))
                except ValueError:
                    raise SpecError(f"column {head[j]}", f"{origin} line {line}: {cell.strip()[:40]!r} is not a "
                                                         "number") from None  # fmt: skip
    except csv.Error as exc:
        raise SpecError("--data", f"{origin}: not CSV ({exc})") from None
    return {h: np.array(c, dtype=float) for h, c in zip(head, cols)}


def _read_parquet(path: Path, origin: str) -> dict:
    try:
        import pyarrow as pa  # optional: only a Parquet log needs it
        import pyarrow.parquet as pq
    except ImportError:
        raise DesignerError("reading a Parquet log needs pyarrow (pip install pyarrow), or give the log as CSV") from None
    try:
        table = pq.read_table(path)
    except (OSError, ValueError, pa.ArrowException) as exc:  # a file pyarrow cannot read is the input's fault
        raise SpecError("--data", f"{origin}: not a Parquet file pyarrow reads ({' '.join(str(exc).split())[:120]})") from None
    head = [str(n) for n in table.column_names]
    _check_head(head, origin)
    if table.num_rows > MAX_LOG_ROWS:
        raise SpecError("--data", f"{origin}: {table.num_rows} rows, more than {MAX_LOG_ROWS}")
    out = {}
    for name in head:
        col = table.column(name)
        try:
            out[name] = np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError):
            raise SpecError(f"column {name}", f"{origin}: of type {col.type}, not numbers") from None
    return out


def _check_head(head, origin: str) -> None:
    if len(head) > MAX_LOG_COLUMNS:
        raise SpecError("--data", f"{origin}: {len(head)} columns, more than {MAX_LOG_COLUMNS}")
    seen = set()
    for h in head:
        if not h:
            raise SpecError("--data", f"{origin}: a column without a name in the header")
        if h in seen:
            raise SpecError(f"column {h}", f"{origin}: named twice in the header")
        seen.add(h)


def read_log(path, columns: dict | None = None) -> Log:
    """The log at ``path`` (``.parquet``/``.pq``: Parquet, anything else CSV with a header row),
    its signals found by :data:`SIGNALS`'s names or ``columns`` (:func:`parse_columns`)."""
    p = Path(path)
    origin = str(p)
    if not p.is_file():
        raise SpecError("--data", f"{origin}: no such file")
    size = p.stat().st_size
    if size > MAX_LOG_BYTES:
        raise SpecError("--data", f"{origin}: {size} bytes, more than {MAX_LOG_BYTES}")
    if p.suffix.lower() in (".parquet", ".pq"):
        table = _read_parquet(p, origin)
    else:
        table = _read_csv(p.read_bytes(), origin)
    return log_from_arrays(table, columns, origin)


def log_from_arrays(table: dict, columns: dict | None = None, origin: str = "<log>") -> Log:
    """A :class:`Log` of ``table`` (``{column name: values}``), checked as :func:`read_log` checks a file."""
    names = {s: s for s in SIGNALS}
    names.update(columns or {})
    _check_columns(table, columns, names, origin)
    got = {s: np.asarray(table[c], dtype=float) for s, c in names.items() if c in table}
    rows = len(got["t"])
    _check_rows(got, rows, names, origin)
    if "u" not in got and "xd" not in got:
        raise SpecError(f"column {names['u']}", f"{origin}: the log needs the command u (open-loop replay) or the "
                                                "reference xd (closed-loop replay)")  # fmt: skip
    t = got["t"]
    step = _uniform_step(t, rows, names, origin)
    ude = got.get("ude_enable")
    if ude is not None:
        _check_ude_enable(ude, names, origin)
    used = {names[s] for s in got}
    return Log(t=t, x=got["x"], u=got.get("u"), xd=got.get("xd"), ude_enable=ude, step=step, source=origin,
               extra=tuple(c for c in table if c not in used))  # fmt: skip


def _check_columns(table: dict, columns: dict | None, names: dict, origin: str) -> None:
    """Refuse a ``--columns`` mapping to a column the log lacks, and a log without t or x."""
    for signal, column in (columns or {}).items():
        if column not in table:
            raise SpecError("--columns", f"{signal}={column}: the log has no column {column!r} "
                                         f"(it has {', '.join(list(table)[:12])})")  # fmt: skip
    for required in ("t", "x"):
        if names[required] not in table:
            raise SpecError(f"column {names[required]}", f"{origin}: the log needs the {SIGNALS[required]} (map it "
                                                         f"with --columns {required}=NAME)")  # fmt: skip


def _check_rows(got: dict, rows: int, names: dict, origin: str) -> None:
    """Refuse too few or too many rows, and a signal with a value that is not finite."""
    if rows < 3:
        raise SpecError("--data", f"{origin}: {rows} rows; a fit needs at least 3 samples")
    if rows > MAX_LOG_ROWS:
        raise SpecError("--data", f"{origin}: {rows} rows, more than {MAX_LOG_ROWS}")
    for s, v in got.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if len(bad):
            raise SpecError(f"column {names[s]}", f"{origin}: row {bad[0] + 1} is {v[bad[0]]!r}, not a finite number")


def _uniform_step(t, rows: int, names: dict, origin: str) -> float:
    """The sample step of the times ``t``, refused unless strictly increasing and uniform within
    :data:`SPACING_TOLERANCE`."""
    dt = np.diff(t)
    if not np.all(dt > 0):
        k = int(np.flatnonzero(~(dt > 0))[0])
        raise SpecError(f"column {names['t']}", f"{origin}: not strictly increasing at row {k + 2}")
    step = float((t[-1] - t[0]) / (rows - 1))
    worst = float(np.max(np.abs(dt - step)) / step)
    if worst > SPACING_TOLERANCE:
        k = int(np.argmax(np.abs(dt - step)))
        raise SpecError(f"column {names['t']}", f"{origin}: not uniformly sampled (step {dt[k]:.6g} s at row {k + 2} "
                                                f"against the mean {step:.6g} s); resample the log")  # fmt: skip
    return step


def _check_ude_enable(ude, names: dict, origin: str) -> None:
    """Refuse an estimator switch that is not 0/1, not on at the start, or switched on again."""
    if not np.all((ude == 0) | (ude == 1)):
        raise SpecError(f"column {names['ude_enable']}", f"{origin}: must hold 0 or 1")
    if ude[0] != 1 or np.any(np.diff(ude) > 0):
        raise SpecError(f"column {names['ude_enable']}", f"{origin}: the estimator must be on at the start and be "
                                                         "switched off at most once (the replay's ude_off_at)")  # fmt: skip
