"""From a parsed system structure to a checked, executable wiring of slaves.

Everything that can be wrong with the wiring is found here, when the system is built, and
reported together: a connector the FMU does not have, a connection that goes the wrong way or
joins different types or units, an input fed twice, an unconnected input without a start value,
a parameter binding naming no parameter, and a loop of direct feedthrough (an algebraic loop),
named by its whole path. (libcosim's ``is_valid_connection``, Drake's algebraic-loop error.)

The :class:`System` holds no run state: it is the wiring (prepared index arrays for the
per-step loop) and the orders the algorithms use. Run state lives in :mod:`orchestrator.master`.
"""

from dataclasses import dataclass

import numpy as np

from .errors import ConfigurationError


@dataclass(frozen=True)
class Link:
    """One connection, resolved: source output -> target input, with a linear transformation."""

    source: str
    output: str
    target: str
    input: str
    factor: float = 1.0
    offset: float = 0.0

    def __str__(self):
        return f"{self.source}.{self.output} -> {self.target}.{self.input}"


#: Variable types the master connects: their values travel through the float64 output cache
#: (Integer and Boolean exactly: every int32 and both booleans are floats).
CONNECTABLE = ("Real", "Integer", "Boolean")


@dataclass(frozen=True)
class InputGroup:
    """A slave's connected inputs of one type, as prepared arrays."""

    type: str
    names: tuple
    vrs: np.ndarray      # value references, uint32
    src: np.ndarray      # their sources' columns in the output cache
    values: np.ndarray   # float64 buffer the loop fills before each set
    factor: np.ndarray
    offset: np.ndarray
    affine: bool         # any factor != 1 or offset != 0 (Real only)


@dataclass(frozen=True)
class OutputGroup:
    """A slave's outputs of one type: one batched get into ``slice`` of the output cache."""

    type: str
    names: tuple
    vrs: np.ndarray
    slice: slice


class SlaveWiring:
    """What the per-step loop needs of one slave: its input and output groups, by type."""

    def __init__(self, slave, offset):
        self.slave = slave
        self.name = slave.name
        self.outputs = []
        for t in CONNECTABLE:
            names = tuple(n for n, v in slave.variables.items() if v.causality == "output" and v.type == t)
            if names:
                vrs = np.array([slave.variables[n].vr for n in names], dtype=np.uint32)
                self.outputs.append(OutputGroup(t, names, vrs, slice(offset, offset + len(names))))
                offset += len(names)
        self.out_names = tuple(n for g in self.outputs for n in g.names)
        self.inputs = []
        self.has_feedthrough = False

    def set_inputs(self, links, column):
        """Prepare the input groups from this slave's incoming links."""
        self.inputs = []
        for t in CONNECTABLE:
            mine = [l for l in links if self.slave.variables[l.input].type == t]
            if not mine:
                continue
            factor = np.array([l.factor for l in mine], dtype=float)
            offset = np.array([l.offset for l in mine], dtype=float)
            self.inputs.append(InputGroup(
                t, tuple(l.input for l in mine),
                np.array([self.slave.variables[l.input].vr for l in mine], dtype=np.uint32),
                np.array([column[(l.source, l.output)] for l in mine], dtype=np.intp),
                np.zeros(len(mine)), factor, offset,
                bool(np.any(factor != 1.0) or np.any(offset != 0.0))))
        connected = {n for g in self.inputs for n in g.names}
        self.has_feedthrough = any(set(deps) & connected for deps in self.slave.feedthrough.values())


class System:
    """A checked system: slaves, links, output columns and the orders of the algorithms.

    Parameters
    ----------
    name : str
    slaves : dict
        ``{component name: slave}`` in the order of the system description.
    links : sequence of Link
    parameters : dict
        ``{component name: {variable: value}}``, applied before initialization.
    order : sequence of str, optional
        Gauss-Seidel order given by the system description; computed from the graph if None.
    path : str, optional
        The file the system came from, for messages.
    """

    def __init__(self, name, slaves, links, parameters=None, order=None, path=None):
        self.name = name
        self.path = path
        self.slaves = dict(slaves)
        self.links = tuple(links)
        self.parameters = {k: dict(v) for k, v in (parameters or {}).items()}
        problems = self.check()
        if problems:
            head = f"{len(problems)} problem(s) in the wiring" if len(problems) > 1 else problems[0]
            raise ConfigurationError(head + (": " + "; ".join(problems) if len(problems) > 1 else ""),
                                     path=path)
        self._layout()
        self.gauss_seidel_order = self._gauss_seidel_order(order)
        self.resolution_order = self._resolution_order()

    # -- checks --------------------------------------------------------------------------------

    def check(self):
        """The list of wiring problems, each one line naming the component and variable."""
        problems = []
        fed = {}
        for link in self.links:
            for comp, var, want in ((link.source, link.output, "output"), (link.target, link.input, "input")):
                if comp not in self.slaves:
                    problems.append(f"{link}: no component '{comp}'")
                    break
                v = self.slaves[comp].variables.get(var)
                if v is None:
                    problems.append(f"{link}: '{comp}' ({self._fmu(comp)}) has no variable '{var}'")
                    break
                if v.causality != want:
                    problems.append(f"{link}: '{comp}.{var}' is {v.causality}, not {want}")
                    break
            else:
                src = self.slaves[link.source].variables[link.output]
                dst = self.slaves[link.target].variables[link.input]
                linear = link.factor != 1.0 or link.offset != 0.0
                if src.type != dst.type:
                    problems.append(f"{link}: type {src.type} -> {dst.type}")
                elif src.type not in CONNECTABLE:
                    problems.append(f"{link}: {src.type} connections are not supported yet "
                                    f"({', '.join(CONNECTABLE)} only)")
                elif linear and src.type != "Real":
                    problems.append(f"{link}: linear transformations apply to Real connections, not {src.type}")
                elif src.unit and dst.unit and src.unit != dst.unit and not linear:
                    problems.append(f"{link}: unit {src.unit} -> {dst.unit} without a conversion")
                key = (link.target, link.input)
                if key in fed:
                    problems.append(f"input '{link.target}.{link.input}' is fed twice: by {fed[key]} and by "
                                    f"{link.source}.{link.output}")
                fed[key] = f"{link.source}.{link.output}"
        for comp, slave in self.slaves.items():
            for name, v in slave.variables.items():
                if v.causality == "input" and (comp, name) not in fed and v.start is None:
                    problems.append(f"input '{comp}.{name}' is not connected and has no start value")
        for comp, values in self.parameters.items():
            if comp not in self.slaves:
                problems.append(f"parameters bound to unknown component '{comp}'")
                continue
            for name in values:
                v = self.slaves[comp].variables.get(name)
                if v is None:
                    problems.append(f"parameter '{comp}.{name}': {self._fmu(comp)} has no such variable")
                elif v.causality not in ("parameter", "input") or v.variability == "constant":
                    problems.append(f"parameter '{comp}.{name}' is a {v.causality} "
                                    f"({v.variability}), which cannot be set")
        if not problems:
            loop = self._algebraic_loop()
            if loop:
                problems.append("algebraic loop (direct feedthrough all the way round): " + " -> ".join(loop))
        return problems

    def _fmu(self, comp):
        path = getattr(self.slaves[comp], "path", None)
        return path.name if path is not None else comp

    def _algebraic_loop(self):
        """A cycle of variables output -> input -> (feedthrough) -> output, or None."""
        succ = {}
        for link in self.links:
            succ.setdefault((link.source, link.output), []).append((link.target, link.input))
        for comp, slave in self.slaves.items():
            for out, deps in slave.feedthrough.items():
                for inp in deps:
                    succ.setdefault((comp, inp), []).append((comp, out))
        state, stack = {}, []

        def visit(node):
            state[node] = 1
            stack.append(node)
            for nxt in succ.get(node, ()):
                if state.get(nxt) == 1:
                    return stack[stack.index(nxt):] + [nxt]
                if nxt not in state:
                    found = visit(nxt)
                    if found:
                        return found
            state[node] = 2
            stack.pop()
            return None

        for node in list(succ):
            if node not in state:
                found = visit(node)
                if found:
                    return [f"{c}.{v}" for c, v in found]
        return None

    # -- layout and orders ---------------------------------------------------------------------

    def _layout(self):
        self.wiring = {}
        self.columns = []
        column = {}
        offset = 0
        for comp, slave in self.slaves.items():
            w = SlaveWiring(slave, offset)
            self.wiring[comp] = w
            for n in w.out_names:
                column[(comp, n)] = offset
                self.columns.append(f"{comp}.{n}")
                offset += 1
        self.column_index = {name: k for k, name in enumerate(self.columns)}
        for comp, w in self.wiring.items():
            w.set_inputs([l for l in self.links if l.target == comp], column)

    def _predecessors(self, feedthrough_only=False):
        pred = {c: [] for c in self.slaves}
        for l in self.links:
            if feedthrough_only:
                deps = self.slaves[l.target].feedthrough
                if not any(l.input in d for d in deps.values()):
                    continue
            if l.source != l.target and l.source not in pred[l.target]:
                pred[l.target].append(l.source)
        return pred

    def _gauss_seidel_order(self, given):
        """Given order, else: sources first, then each component after those feeding it.

        Where the graph has a cycle (every closed loop has one), the component stepped next is
        the one with the fewest sources not yet stepped, ties broken by the order of the
        system description. In the Delta loop this steps trajectory, controller, motors,
        mechanics, disturbance: the controller samples the mechanics at t_k, and the mechanics
        sees the motor torque of the step it is about to take.
        """
        names = list(self.slaves)
        if given:
            missing = set(names) - set(given)
            extra = set(given) - set(names)
            if missing or extra or len(given) != len(set(given)):
                raise ConfigurationError(
                    f"Gauss-Seidel order must name every component once (missing {sorted(missing)}, "
                    f"unknown {sorted(extra)})", path=self.path)
            return tuple(given)
        pred = self._predecessors()
        done, order = set(), []
        while len(order) < len(names):
            ready = [n for n in names if n not in done and all(p in done for p in pred[n])]
            if ready:
                pick = ready[0]
            else:
                rest = [n for n in names if n not in done]
                pick = min(rest, key=lambda n: (sum(p not in done for p in pred[n]), names.index(n)))
            order.append(pick)
            done.add(pick)
        return tuple(order)

    def _resolution_order(self):
        """Slaves whose outputs depend on connected inputs, sources first (a DAG: loops refused)."""
        pred = self._predecessors(feedthrough_only=True)
        names = [n for n in self.slaves if self.wiring[n].has_feedthrough]
        order, done = [], set()
        pending = list(names)
        while pending:
            for n in pending:
                if all(p in done or p not in names for p in pred[n]):
                    order.append(n)
                    done.add(n)
                    pending.remove(n)
                    break
            else:  # a slave-level cycle without a variable-level loop: resolve by repetition
                return tuple(order) + tuple(pending) * len(pending)
        return tuple(order)
