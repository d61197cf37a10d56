"""The master algorithm: fixed-step co-simulation of a :class:`orchestrator.system.System`.

Time is counted in steps, never accumulated: t_k = t0 + k h (libcosim, FMPy's simulateCS).

All outputs of all slaves live in one float64 array, the *output cache*; each slave's outputs
of one type are one contiguous slice of it, read with one batched ``fmi2GetReal`` (or
``fmi2GetInteger``/``fmi2GetBoolean``, copied into the cache: floats hold both exactly). Each
slave's inputs of one type are gathered from the cache with one prepared index array (and an
affine transformation where a Real connection has one) and written with one batched set call.
No names or dicts are looked up in the per-step loop.

Algorithms (selectable, :data:`ALGORITHMS`):

- **Gauss-Seidel**: the slaves are stepped one after the other in the system's order; each
  takes its inputs from the cache as it is, so a slave stepped after its source sees the
  source's output at t_{k+1}.
- **Jacobi**: every slave takes its inputs at t_k, then all are stepped.

After the step, outputs with direct feedthrough are *resolved* at t_{k+1}: the slaves that
have them take their inputs again in dependency order and are read again, so the recorded
values and the inputs of the next step are consistent at each communication point.

Initialization applies the parameter bindings and start values, enters initialization mode,
propagates outputs through the connections in dependency order, exits, and resolves once more.

Observers (a recorder, a progress bar) are called after initialization and after every step
with the time and the cache; they read, never write.
"""

import numpy as np

from .errors import CosimError, FmuError

ALGORITHMS = ("gauss-seidel", "jacobi")

# A stop asked for from outside (a signal handler): checked between steps, never inside an
# FMU's code, so the run ends cleanly and writes what it recorded. Process-wide by nature.
_stop_request = []


def request_stop(reason):
    """Ask every running master in this process to stop after its current step."""
    _stop_request.append(reason)


class Interrupted(CosimError):
    """The run was stopped from outside (a signal) between two steps."""


class _Ports:
    """One slave's prepared calls: gather and set its inputs, step it, read its outputs."""

    __slots__ = ("push", "pull", "do_step")

    def __init__(self, w, cache):
        self.do_step = w.slave.do_step
        pushes = [self._push(w.slave, g, cache) for g in w.inputs]
        pulls = [w.slave.getter(g.vrs, cache[g.slice], g.type) for g in w.outputs]
        self.push = _chain(pushes)
        self.pull = _chain(pulls)

    @staticmethod
    def _push(slave, g, cache):
        setter = slave.setter(g.vrs, g.values, g.type)
        src, vals, take = g.src, g.values, np.take
        if not g.affine:
            def push(t):
                take(cache, src, out=vals)
                setter(t)
            return push
        factor, offset = g.factor, g.offset

        def push_affine(t):
            take(cache, src, out=vals)
            np.multiply(vals, factor, out=vals)
            np.add(vals, offset, out=vals)
            setter(t)
        return push_affine


def _chain(calls):
    """One call for a list of calls (the common cases without a loop)."""
    if not calls:
        return _nothing
    if len(calls) == 1:
        return calls[0]

    def chained(t=None):
        for c in calls:
            c(t)
    return chained


def _nothing(t=None):
    pass


class Master:
    """Runs one system from ``start`` to ``stop`` with the fixed step ``step``.

    Parameters
    ----------
    system : orchestrator.system.System
    step, start, stop : float
        Communication step and time interval [s]. The number of steps is
        ``round((stop - start) / step)``; it must be a whole number to within 1e-9.
    algorithm : {'gauss-seidel', 'jacobi'}
    observers : sequence
        Objects with ``started(master)``, ``observe(k, t, cache)`` and ``finished(master, error)``.
    """

    def __init__(self, system, step, start, stop, algorithm="gauss-seidel", observers=()):
        if algorithm not in ALGORITHMS:
            raise CosimError(f"unknown algorithm {algorithm!r}; choose one of {ALGORITHMS}")
        if not (step > 0 and np.isfinite(step)):
            raise CosimError(f"step size {step!r} must be finite and > 0")
        if not stop > start:
            raise CosimError(f"stop time {stop!r} must be after the start time {start!r}")
        n = (stop - start) / step
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise CosimError(f"the interval {start}..{stop} s is not a whole number of steps of {step} s")
        self.system = system
        self.step = float(step)
        self.start = float(start)
        self.stop = float(stop)
        self.n_steps = int(round(n))
        self.algorithm = algorithm
        self.observers = list(observers)
        self.cache = np.zeros(len(system.columns))
        self.k = 0
        self.time = self.start
        w = system.wiring
        order = system.gauss_seidel_order if algorithm == "gauss-seidel" else tuple(system.slaves)
        self._instantiated = []
        # Prepared FMI calls: each slave's inputs from its value buffer, its outputs straight
        # into its slice of the cache (pointers computed once, here). The loops below run over
        # lists of these: no names or dicts are looked up per step.
        self._ports = {n: _Ports(ww, self.cache) for n, ww in w.items()}
        self._step_ports = [self._ports[n] for n in order]
        self._resolve_ports = [self._ports[n] for n in system.resolution_order]

    # -- the inner loop ------------------------------------------------------------------------

    def _resolve(self, t):
        for p in self._resolve_ports:
            p.push(t)
            p.pull(t)

    def do_step(self):
        """Advance every slave from t_k to t_{k+1}."""
        t, h = self.time, self.step
        t1 = self.start + (self.k + 1) * h
        if self.algorithm == "gauss-seidel":
            for p in self._step_ports:
                p.push(t)
                p.do_step(t, h)
                p.pull(t1)
        else:
            for p in self._step_ports:
                p.push(t)
            for p in self._step_ports:
                p.do_step(t, h)
            for p in self._step_ports:
                p.pull(t1)
        self.k += 1
        self.time = t1
        self._resolve(t1)

    # -- life cycle ----------------------------------------------------------------------------

    def initialize(self):
        """Instantiate, apply parameters and start values, initialize and propagate outputs."""
        system = self.system
        for name, slave in system.slaves.items():
            slave.instantiate()
            self._instantiated.append(slave)
            slave.setup_experiment(self.start, self.stop)
            for var, value in system.parameters.get(name, {}).items():
                slave.set_start(var, value)
        for slave in system.slaves.values():
            slave.enter_initialization_mode()
        ports = list(self._ports.values())
        # Outputs in dependency order: every slave's, then those with feedthrough again in
        # order; then every input from them, so that initialization ends consistent.
        for p in ports:
            p.pull(self.start)
        self._resolve(self.start)
        for p in ports:
            p.push(self.start)
        for slave in system.slaves.values():
            slave.exit_initialization_mode()
        for p in ports:
            p.pull(self.start)
        self._resolve(self.start)

    def run(self):
        """Initialize, step to the stop time, terminate. Observers see every step.

        On failure, the observers are told where it stopped (so that what was recorded is
        written), every instance is freed, and the error is raised again.
        """
        error = None
        try:
            for ob in self.observers:
                ob.started(self)
            self.initialize()
            for ob in self.observers:
                ob.observe(0, self.time, self.cache)
            for _ in range(self.n_steps):
                self.do_step()
                for ob in self.observers:
                    ob.observe(self.k, self.time, self.cache)
                if _stop_request:
                    raise Interrupted(_stop_request.pop(), time=self.time)
        except BaseException as e:
            error = e
            raise
        finally:
            self._release()
            for ob in self.observers:
                ob.finished(self, error)

    def _release(self):
        for slave in self._instantiated:
            try:
                slave.terminate()
            except FmuError:
                pass
            slave.free()
        self._instantiated = []
