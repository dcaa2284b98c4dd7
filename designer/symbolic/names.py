"""Names of the generated interface: what every controller and every simulated world calls things.

The spec's own names (plant parameters, gains) may not take any of these; the full reserved set
is derived from this module, the laws' own signals, states and gains, and the catalogue
(:func:`designer.spec.names.reserved`).
"""

from __future__ import annotations

import re

__all__ = ["INPUTS", "BASE_OUTPUTS", "LOG_COLUMNS", "FAULT_INPUT", "FAULT_NUMERIC", "FAULT_CONFIG", "CONFIG_FAULT_FIELD",
           "STEP_NAMES", "WORLD_NAMES", "TEST_SIGNALS",
           "LOOP_KNOBS", "GENERATED_PATTERN", "C_KEYWORDS", "PY_KEYWORDS", "C_HEADERS", "HEADER_CONSTANTS"]  # fmt: skip

#: the inputs of CONTRACT section 3, in order: (name, "real" | "int", doc)
INPUTS = (
    ("x", "real", "measured position"),
    ("y", "real", "measured velocity"),
    ("xd", "real", "reference x_d"),
    ("xd_dot", "real", "first derivative of x_d"),
    ("xd_ddot", "real", "second derivative of x_d"),
    ("ude_enable", "int", "0: u_n = 0 (estimator off); other values: u_n = -w_hat"),
)
#: output fields every controller has, in this order (CONTRACT section 3 first)
BASE_OUTPUTS = ("u", "sigma", "w_hat", "e1", "e2", "u_raw")
#: the columns of a simulated log before the controller's outputs (the engine's and the twin's)
LOG_COLUMNS = ("t", "x", "y", "xd", "xd_dot", "xd_ddot", "w", "ude_enable", "x_meas", "u_plant", "w_ext")
#: fault codes of the output field ``fault`` (0: none)
FAULT_INPUT = 1  # an input is garbage: x, y, xd, xd_dot or xd_ddot is NaN, infinite or beyond input_max
FAULT_NUMERIC = 2  # a non-finite intermediate: an output or a next state would be NaN or infinite
#: the controller cannot run at all: init was given parameters outside their rules
#: (designer.symbolic.rules), or the build lets a NaN compare equal to itself -- every step faults
FAULT_CONFIG = 3
#: the state field that holds FAULT_CONFIG (or 0): set by init, cleared by a retune that succeeds
CONFIG_FAULT_FIELD = "config_fault"
#: the structural constants every controller header defines besides its law's own
#: (:meth:`designer.laws.base.Law.constant_names`), as ``<NAME>_<constant>``: the default of
#: ``params->input_max``
HEADER_CONSTANTS = ("INPUT_MAX",)

#: names the step, its structs and its checks use besides the inputs, outputs and the law's own
STEP_NAMES = ("Ts", "u_min", "u_max", "state_max", "input_max", "tau", "u_eq", "u_n", "v", "w", "fault", "u_last", "u_out",
              "ude_on", "params", "state", "in", "out", "t", "s", "y_hat", CONFIG_FAULT_FIELD)  # fmt: skip

#: run-time knobs of the simulated world's disturbance, (name, default, doc): the spec's w
#: scaled, plus the test signals the measured battery injects (a sinusoid and a step)
TEST_SIGNALS = (
    ("dist_scale", 1.0, "scale of the spec's disturbance w(t, x, y)"),
    ("test_amp", 0.0, "amplitude of the test sinusoid added to w"),
    ("test_omega", 1.0, "frequency of the test sinusoid, rad/s"),
    ("test_step", 0.0, "height of the test step added to w"),
    ("test_step_time", 0.0, "time of the test step, s (w jumps for t > test_step_time)"),
)
#: run-time knobs of the loop itself, (name, default, doc); the C and the Python loop read them
LOOP_KNOBS = (
    ("input_gain", 1.0, "factor c on the controller's u before the plant (before the valve map on the rig)"),
    ("delay_samples", 0.0, "extra whole samples of delay on u, 0 to the loop's delay buffer"),
    ("ref_scale", 1.0, "scale of x_d(t) and its derivatives (0: regulation at x_d = 0)"),
    ("sensing", 1.0, "with [io]: 1 the sensor, noise and ADC chain; 0 the exact position plus noise"),
    ("abort_e1", 1e300, "the run stops at the first sample with |e1| above this or not finite"),
)
#: the simulated world's other parameters
WORLD_NAMES = tuple(n for n, _, _ in TEST_SIGNALS + LOOP_KNOBS) + (
    "x0", "y0", "noise", "plant_substeps", "plant_rk4", "adc_levels", "adc_volts_min", "adc_volts_max", "pa0", "pb0", "volts")  # fmt: skip

#: names the lowering and the model make up: common sub-expressions, hoisted parameter values,
#: root temporaries, next-state values, the [io] and nominal-model prefixes, estimator states
GENERATED_PATTERN = re.compile(r"(?:(?:cse|pre|zf|zd)\d+|(?:abs|pow|cbrt|sqrt|io|nom)_\w*|\w+_(?:euler|next))\Z")

C_KEYWORDS = frozenset(
    """auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef union
    unsigned void volatile while _Bool _Complex _Imaginary _Alignas _Alignof _Atomic _Generic
    _Noreturn _Static_assert _Thread_local bool true false alignas alignof and and_eq asm bitand
    bitor catch class compl concept const_cast consteval constexpr constinit co_await co_return
    co_yield decltype delete dynamic_cast explicit export friend mutable namespace new noexcept not
    not_eq nullptr operator or or_eq private protected public reinterpret_cast requires
    static_assert static_cast template this thread_local throw try typeid typename using virtual
    wchar_t xor xor_eq char8_t char16_t char32_t""".split()
)
PY_KEYWORDS = frozenset(
    """False None True and as assert async await break class continue def del elif else except
    finally for from global if import in is lambda nonlocal not or pass raise return try while
    with yield match case self""".split()
)
#: a spec ``name`` equal to one of these would make ``#include "<name>.h"`` shadow a C header
C_HEADERS = frozenset(
    """assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal
    stdalign stdarg stdatomic stdbool stddef stdint stdio stdlib stdnoreturn string tgmath threads
    time uchar wchar wctype""".split()
)
