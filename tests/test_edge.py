"""Real odd roots at the edges: e2 < 0, e2 = 0, |e2| = 1e-300, subnormal -- against mpmath."""

import math

import mpmath
import pytest

from conftest import EXAMPLES, need_tool
from designer.build import build
from designer.util.files import write_files
from designer.spec import load_spec
from designer.verification import load_reference, open_controller

E2 = [0.0, -0.0, 1e-300, -1e-300, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-310, -0.7, 3.5, -1e3]
E1 = [0.0, 1e-300, -0.25]


def exact(e1, e2, p, q, rho):
    """sigma and u_eq in 60-digit arithmetic, real roots taken by sign (independent of the code)."""
    mpmath.mp.dps = 60
    a = mpmath.mpf(p) / q
    E1m, E2m = mpmath.mpf(e1), mpmath.mpf(e2)
    sroot = lambda v, r: mpmath.sign(v) * abs(v) ** r  # noqa: E731  (odd numerators here)
    sigma = E1m + sroot(E2m, a)
    u_eq = -mpmath.mpf(q) / p * sroot(E2m, 2 - a) - rho * sigma
    return float(sigma), float(u_eq)


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    need_tool("gcc")
    tmp = tmp_path_factory.mktemp("edge")
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    b = build(spec)
    out = write_files(b.files, tmp / spec.name)
    return spec, load_reference(out), open_controller(out)


@pytest.mark.slow
@pytest.mark.parametrize("e1", E1)
@pytest.mark.parametrize("e2", E2)
def test_edge_values(controllers, e1, e2):
    spec, ref, cctl = controllers
    g = spec.gains
    sigma, u_eq = exact(e1, e2, g["p"], g["q"], g["rho"])
    py = ref.Controller().step(e1, e2, 0.0, 0.0, 0.0)
    cctl.reset()
    c = dict(zip(cctl.outputs, cctl.step_row((e1, e2, 0.0, 0.0, 0.0, 1))))
    for got in (py.sigma, c["sigma"]):
        assert math.isfinite(got)
        assert got == pytest.approx(sigma, rel=1e-12, abs=0.0) or got == sigma
    for got in (py.u_eq, c["u_eq"]):
        assert math.isfinite(got)
        assert got == pytest.approx(u_eq, rel=1e-12, abs=0.0) or got == u_eq
