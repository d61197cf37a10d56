"""Integer and Boolean connections, through two small FMUs built here with plain pythonfmu."""

import textwrap

import numpy as np
import pytest

from orchestrator.errors import ConfigurationError
from orchestrator.master import Master
from orchestrator.recorder import Recorder
from orchestrator.slaves import FmuSlave
from orchestrator.system import Link, System

COUNTER = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Integer, Boolean, Real


class TypedCounter(Fmi2Slave):
    """Counts its steps: n (Integer), odd (Boolean), x = n / 2 (Real)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n, self.odd, self.x = 0, False, 0.0
        self.register_variable(Integer("n", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("odd", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        self.n += 1
        self.odd = self.n % 2 == 1
        self.x = self.n / 2
        return True
'''

SINK = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Integer, Boolean, Real


class TypedSink(Fmi2Slave):
    """y = m + (100 if flag else 0) + r, all inputs direct feedthrough."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.flag, self.r = 0, False, 0.0
        self.register_variable(Integer("m", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Real("r", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=self.value))

    def value(self):
        return self.m + (100 if self.flag else 0) + self.r

    def do_step(self, t, h):
        return True
'''


@pytest.fixture(scope="module")
def typed_fmus(tmp_path_factory):
    from pythonfmu.builder import FmuBuilder

    tmp = tmp_path_factory.mktemp("typed")
    paths = {}
    for name, code in (("typed_counter_fmu", COUNTER), ("typed_sink_fmu", SINK)):
        script = tmp / f"{name}.py"
        script.write_text(textwrap.dedent(code))
        paths[name] = FmuBuilder.build_FMU(script, dest=tmp)
    return paths["typed_counter_fmu"], paths["typed_sink_fmu"]


def system(typed_fmus, links):
    counter, sink = typed_fmus
    slaves = {"counter": FmuSlave("counter", counter), "sink": FmuSlave("sink", sink)}
    return System("typed", slaves, [Link(*l) for l in links])


WIRED = [("counter", "n", "sink", "m"), ("counter", "odd", "sink", "flag"), ("counter", "x", "sink", "r")]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_integer_and_boolean_values_cross_connections_exactly(typed_fmus, algorithm):
    s = system(typed_fmus, WIRED)
    rec = Recorder()
    Master(s, 0.1, 0.0, 1.0, algorithm, [rec]).run()
    n = np.arange(11)
    np.testing.assert_array_equal(rec.column("counter.n"), n)
    np.testing.assert_array_equal(rec.column("counter.odd"), n % 2)
    # resolved at every communication point, whatever the algorithm
    np.testing.assert_array_equal(rec.column("sink.y"), n + 100 * (n % 2) + n / 2)


@pytest.mark.parametrize("links,match", [
    ([("counter", "n", "sink", "r")], r"counter\.n -> sink\.r: type Integer -> Real"),
    ([("counter", "odd", "sink", "m")], r"type Boolean -> Integer"),
], ids=["integer-to-real", "boolean-to-integer"])
def test_type_mismatch_is_refused(typed_fmus, links, match):
    with pytest.raises(ConfigurationError, match=match):
        system(typed_fmus, links)


def test_linear_transformation_on_an_integer_is_refused(typed_fmus):
    counter, sink = typed_fmus
    slaves = {"counter": FmuSlave("counter", counter), "sink": FmuSlave("sink", sink)}
    with pytest.raises(ConfigurationError, match="linear transformations apply to Real connections, not Integer"):
        System("typed", slaves, [Link("counter", "n", "sink", "m", factor=2.0)])
