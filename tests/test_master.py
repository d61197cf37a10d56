"""The master alone, on small mock blocks run in-process (no FMUs)."""

import numpy as np
import pytest

from components.errors import InputError
from components.ports import Block, Port
from orchestrator.errors import ConfigurationError, CosimError, FmuError
from orchestrator.master import Master
from orchestrator.recorder import Recorder
from orchestrator.slaves import BlockSlave
from orchestrator.system import Link, System


class Clock(Block):
    """Output y = t."""

    PORTS = (Port("y", "output", "1", 0.0, "time"),)

    def output(self, t, u):
        return np.array([t])


class Timer(Clock):
    """Output y = t, in seconds."""

    PORTS = (Port("y", "output", "s", 0.0, "time"),)


class Integrator(Block):
    """x' = u, exact for a held input."""

    PORTS = (Port("x0", "parameter", "1", 0.0, "initial state"),
             Port("u", "input", "1", 0.0, "rate"),
             Port("x", "output", "1", 0.0, "state"))

    def _initialize(self, t0, u):
        self.x = self.x0

    def output(self, t, u):
        return np.array([self.x])

    def advance(self, t, h, u):
        self.x += h * u[0]


class Gain(Block):
    """y = k u (direct feedthrough)."""

    PORTS = (Port("k", "parameter", "1", 2.0, "gain"),
             Port("u", "input", "1", 0.0, "in"),
             Port("y", "output", "1", 0.0, "out", depends_on=("u",)))

    def output(self, t, u):
        return np.array([self.k * u[0]])


class Breaks(Block):
    """Fails in advance once t reaches t_fail."""

    PORTS = (Port("t_fail", "parameter", "s", 0.5, "when"),
             Port("y", "output", "1", 0.0, "out"))

    def output(self, t, u):
        return np.array([1.0])

    def advance(self, t, h, u):
        if t + 1e-12 >= self.t_fail:
            raise InputError("the mock gave up", "y")


def system(blocks, links, parameters=None, order=None):
    slaves = {name: BlockSlave(name, cls) for name, cls in blocks.items()}
    return System("mock", slaves, [Link(*l) for l in links], parameters or {}, order)


def run(sys_, h, t_stop, algorithm="gauss-seidel"):
    rec = Recorder()
    Master(sys_, h, 0.0, t_stop, algorithm, [rec]).run()
    return rec


@pytest.mark.parametrize("algorithm,expected", [
    # clock stepped first: during [t_k, t_k+1] the integrator sees t_{k+1}: x_n = h^2 n(n+1)/2
    ("gauss-seidel", lambda n, h: h * h * n * (n + 1) / 2),
    # every slave takes inputs at t_k: x_n = h^2 n(n-1)/2
    ("jacobi", lambda n, h: h * h * n * (n - 1) / 2),
])
def test_gauss_seidel_and_jacobi_orderings(algorithm, expected):
    s = system({"clock": Clock, "int": Integrator}, [("clock", "y", "int", "u")])
    rec = run(s, 0.1, 1.0, algorithm)
    n = np.arange(11)
    np.testing.assert_allclose(rec.column("int.x"), expected(n, 0.1), rtol=1e-12, atol=1e-15)


def test_time_is_counted_not_accumulated():
    s = system({"clock": Clock}, [])
    rec = run(s, 0.1, 100.0)
    t = rec.column("time")
    assert np.array_equal(t, 0.1 * np.arange(1001))
    assert t[-1] == 100.0  # summing 0.1 a thousand times gives 99.9999999999986


def test_feedthrough_chain_is_resolved_at_each_communication_point():
    s = system({"int": Integrator, "g1": Gain, "g2": Gain, "clock": Clock},
               [("clock", "y", "int", "u"), ("int", "x", "g1", "u"), ("g1", "y", "g2", "u")],
               {"int": {"x0": 1.0}, "g1": {"k": 3.0}, "g2": {"k": -0.5}})
    rec = run(s, 0.01, 0.2)
    np.testing.assert_allclose(rec.column("g2.y"), -1.5 * rec.column("int.x"), rtol=1e-15)
    assert s.resolution_order == ("g1", "g2")


def test_gauss_seidel_order_follows_the_graph():
    s = system({"g": Gain, "int": Integrator, "clock": Clock},
               [("clock", "y", "int", "u"), ("int", "x", "g", "u")])
    assert s.gauss_seidel_order == ("clock", "int", "g")


def test_algebraic_loop_is_refused_with_its_path():
    with pytest.raises(ConfigurationError, match=r"algebraic loop.*a\.y -> b\.u -> b\.y -> a\.u"):
        system({"a": Gain, "b": Gain}, [("a", "y", "b", "u"), ("b", "y", "a", "u")])


def test_loop_through_a_state_is_fine():
    s = system({"a": Gain, "int": Integrator}, [("a", "y", "int", "u"), ("int", "x", "a", "u")],
               {"int": {"x0": 1.0}, "a": {"k": -1.0}})
    rec = run(s, 0.001, 1.0)
    # x' = -x, explicit Euler at 1 ms: (1 - h)^n
    assert rec.column("int.x")[-1] == pytest.approx((1 - 0.001) ** 1000, rel=1e-12)


@pytest.mark.parametrize("links,match", [
    ([("a", "y", "b", "u"), ("c", "y", "b", "u")], "fed twice"),
    ([("a", "nope", "b", "u")], "has no variable 'nope'"),
    ([("a", "u", "b", "u")], "is input, not output"),
    ([("a", "y", "zzz", "u")], "no component 'zzz'"),
], ids=["fed-twice", "unknown-variable", "wrong-direction", "unknown-component"])
def test_wiring_errors_name_the_path(links, match):
    with pytest.raises(ConfigurationError, match=match):
        system({"a": Gain, "b": Gain, "c": Gain}, links)


def test_unit_mismatch_is_refused():
    with pytest.raises(ConfigurationError, match=r"unit s -> 1 without a conversion"):
        system({"clock": Timer, "g": Gain}, [("clock", "y", "g", "u")])


def test_linear_transformation_converts_units():
    s = System("mock", {"clock": BlockSlave("clock", Clock), "g": BlockSlave("g", Gain)},
               [Link("clock", "y", "g", "u", factor=1000.0, offset=1.0)], {"g": {"k": 1.0}})
    rec = run(s, 0.5, 1.0)
    np.testing.assert_allclose(rec.column("g.y"), [1.0, 501.0, 1001.0])


def test_unknown_parameter_is_refused():
    with pytest.raises(ConfigurationError, match="parameter 'a.kk'"):
        system({"a": Gain}, [], {"a": {"kk": 1.0}})


def test_failure_keeps_what_was_recorded_and_says_where():
    s = system({"b": Breaks, "clock": Clock}, [])
    rec = Recorder()
    with pytest.raises(FmuError, match=r"'b\.y': t = 0\.5 s: the mock gave up"):
        Master(s, 0.1, 0.0, 1.0, observers=[rec]).run()
    assert not rec.completed
    assert rec.stopped_at == pytest.approx(0.5)
    np.testing.assert_allclose(rec.column("time"), [0.0, 0.1, 0.2, 0.3, 0.4, 0.5])


@pytest.mark.parametrize("kw,match", [
    (dict(step=0.0, start=0.0, stop=1.0), "step size"),
    (dict(step=-1e-3, start=0.0, stop=1.0), "step size"),
    (dict(step=0.3, start=0.0, stop=1.0), "whole number of steps"),
    (dict(step=0.1, start=1.0, stop=1.0), "stop time"),
], ids=["zero-step", "negative-step", "fractional", "empty-interval"])
def test_bad_experiment_settings(kw, match):
    s = system({"clock": Clock}, [])
    with pytest.raises(CosimError, match=match):
        Master(s, kw["step"], kw["start"], kw["stop"])
