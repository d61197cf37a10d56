"""Run a system description end to end: the function behind ``deltacosim run``.

:func:`simulate` is a plain function with no global state: it takes a system (``.ssd``, a
folder holding ``SystemStructure.ssd``, or an ``.ssp`` archive) and parameter overrides, and
returns a :class:`RunResult` with the recorded table and the tracking metrics. It can run
inside a Dask worker as it is.

Everything a user can get wrong is refused before the first step, in one line naming the
file, component or variable: the arguments (step, interval, recording interval, algorithm),
the output folder (a file, or not writable), each FMU file (not a zip, no binary for this
platform, not FMI 2.0, model exchange only), the connectors against the FMU's variables
(kind, type, unit), and every parameter value, bound or overridden, against its variable
(it must exist and be settable, be of the variable's type, a string from the command line is
converted to that type, and a number must be finite and inside the declared min/max).

With an output folder the run writes, as it goes, ``results.csv`` (streamed: memory stays flat
however long the run) and ``metadata.json`` (``"status": "running"`` until the end), then the
figures. When the run fails mid-way, the rows up to the last good step are on disk, the
metadata says where it stopped and why, and the error is raised again with the result
attached (``error.run_result``).

The metadata makes the run repeatable (:func:`repeat_arguments`, ``deltacosim run --repeat``):
the arguments, the effective value, unit and origin of every parameter of every component
(read back from the FMU instances after initialization; in-process slaves and String
parameters: the value set), the sha256 of the system file, of every parameter set and of
every FMU, the git commit of the checkout (and whether it was dirty), the package versions,
the sampling and order, and the unit of every column.
"""

import difflib
import hashlib
import json
import math
import os
import platform
import subprocess
import time as _time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import ssp
from .errors import ConfigurationError, CosimError, FmuError, OutputError, SspError, UsageError
from .master import ALGORITHMS, Interrupted, Master
from .metrics import TrackingMonitor
from .plugin import NO_PLUGIN
from .recorder import FiniteCheck, Progress, Recorder

FMU_MIME = "application/x-fmu-sharedlibrary"

#: The files a run writes into its output folder (and removes there before it writes anew).
OUTPUT_FILES = ("results.csv", "metadata.json", "tracking_error.png", "tracking.png")

#: Largest total uncompressed size of an FMU archive (as for .ssp archives).
MAX_FMU_SIZE = ssp.MAX_UNCOMPRESSED_SIZE


# -- arguments ------------------------------------------------------------------------------------


def _number(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise UsageError(f"{name} must be a number, not {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise UsageError(f"{name} must be a finite number, not {value!r}")
    return value


def check_interval(start, stop, step):
    """Refuse an interval and step the master cannot run: return ``(start, stop, step)`` as floats.

    The step must be > 0 and no longer than the interval, the stop after the start, and the
    interval a whole number of steps (to 1e-9 relative, as the master counts them).
    """
    start, stop, step = _number("the start time", start), _number("the stop time", stop), _number("the step size", step)
    if not step > 0:
        raise UsageError(f"the step size must be > 0, not {step:g} s")
    if not stop > start:
        raise UsageError(f"the stop time {stop:g} s is not after the start time {start:g} s")
    if step > stop - start:
        raise UsageError(f"the step size {step:g} s is longer than the run ({start:g} s to {stop:g} s)")
    n = (stop - start) / step
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise UsageError(f"the interval {start:g}..{stop:g} s is not a whole number of steps of {step:g} s")
    return start, stop, step


def check_every(every):
    """The recording interval as an int >= 1, or :class:`UsageError`."""
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise UsageError(f"the recording interval must be a whole number of steps >= 1, not {every!r}")
    return int(every)


def prepare_output(out_dir):
    """Make ``out_dir`` a folder this process can write into; return whether it was created.

    Refused, naming the folder: a file of that name, a parent that is a file, a folder that
    cannot be created or written (checked by creating and removing a probe file in it).
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError("the output folder is a file", path=out_dir)
    created = not out_dir.exists()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        parent = next((p for p in out_dir.parents if p.exists()), None)
        raise OutputError(f"cannot create the output folder: {parent} is a file", path=out_dir) from None
    except OSError as e:
        raise OutputError(f"cannot create the output folder: {e.strerror}", path=out_dir) from None
    probe = out_dir / f".deltacosim-probe-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        if created:
            _remove_if_empty(out_dir)
        raise OutputError(f"cannot write in the output folder: {e.strerror}", path=out_dir) from None
    return created


def _remove_if_empty(folder):
    try:
        folder.rmdir()
    except OSError:
        pass


# -- FMU files and slaves -------------------------------------------------------------------------


def check_fmu_file(path):
    """Refuse a file that is not an FMI 2.0 co-simulation FMU this platform can run.

    Checked from the archive alone, before anything is extracted: a zip file, members that
    stay inside it and a total size under :data:`MAX_FMU_SIZE`, a ``modelDescription.xml``
    (parsed without DTDs or entities), ``fmiVersion="2.0"``, a ``CoSimulation`` element,
    and the binary ``binaries/<platform>/<modelIdentifier><ext>``.
    """
    import fmpy
    from lxml import etree

    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise FmuError("cannot read FMU: not a zip archive", path=path)
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
            names = {i.filename for i in infos}
            unsafe = [i.filename for i in infos if _unsafe_member(i.filename)]
            size = sum(i.file_size for i in infos)
            text = z.read("modelDescription.xml") if "modelDescription.xml" in names and not unsafe \
                and size <= MAX_FMU_SIZE else None
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, RuntimeError, EOFError) as e:
        raise FmuError(f"cannot read FMU: {e}", path=path) from None
    if unsafe:
        raise FmuError(f"cannot read FMU: unsafe archive member '{unsafe[0]}'", path=path)
    if size > MAX_FMU_SIZE:
        raise FmuError(f"cannot read FMU: its members exceed {MAX_FMU_SIZE} bytes uncompressed", path=path)
    if text is None:
        raise FmuError("cannot read FMU: no modelDescription.xml in the archive", path=path)
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        root = etree.fromstring(text, parser)
    except etree.XMLSyntaxError as e:
        raise FmuError(f"cannot read FMU: modelDescription.xml is not XML: {e}", path=path) from None
    version = root.get("fmiVersion")
    if root.tag == "fmiModelDescription" and version is None:
        version = "3.0?"  # FMI 3.0 names the attribute fmiVersion too; a missing one is not 2.0
    if version != "2.0":
        raise FmuError(f"FMI {version} FMU: only FMI 2.0 co-simulation FMUs are supported", path=path)
    cs = root.find("CoSimulation")
    if cs is None:
        raise FmuError("model exchange only (no CoSimulation element): only FMI 2.0 co-simulation FMUs "
                       "are supported", path=path)
    binary = f"binaries/{fmpy.platform}/{cs.get('modelIdentifier')}{fmpy.sharedLibraryExtension}"
    if binary not in names:
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2
                       and n.split("/")[2]})
        raise FmuError(f"no binary for this platform: {binary} is not in the archive "
                       f"(it has {', '.join(have) if have else 'no binaries'})", path=path)


def _unsafe_member(name):
    """Whether a zip member name would leave the extraction folder (absolute, a drive, '..')."""
    parts = name.replace("\\", "/").split("/")
    return name.startswith(("/", "\\")) or ":" in parts[0] or ".." in parts


def resolve_source(source, plugin=NO_PLUGIN):
    """``source`` if it names a file or folder, else the plugin's system of that name (a shipped
    experiment: ``deltacosim run helix_pd``), else ``source`` unchanged (reported missing later).

    Raises
    ------
    SspError
        If ``source`` is a bare name (no folder, no suffix) that is neither a file or folder nor
        one of the systems the plugin names (a plugin naming none leaves it to be reported missing).
    """
    text = str(source)
    if Path(text).exists() or "/" in text or "\\" in text:
        return source
    found = plugin.resolve_system(text)
    if found is not None:
        return found
    if text and not Path(text).suffix and plugin.system_names():
        # a bare name, and the plugin has named systems: the user meant one of them
        close = plugin.closest_system_name(text)
        hint = f"; did you mean {close!r}?" if close else ""
        raise SspError("no such file or folder, and no shipped experiment of that name "
                       f"(`list` shows them){hint}", path=text)
    return source


def resolve_fmu(structure, component, fmu_dirs, plugin=NO_PLUGIN):
    """The ``.fmu`` file of ``component``: its ``source`` beside the .ssd, else by name in
    ``fmu_dirs``, else the one the plugin provides (the Delta suite builds its own on demand)."""
    beside = structure.source_path(component.name)
    if beside.is_file():
        return beside
    tried = [str(beside)]
    for d in fmu_dirs or ():
        candidate = Path(d) / Path(component.source).name
        if candidate.is_file():
            return candidate
        tried.append(str(candidate))
    provided = plugin.provide_fmu(Path(component.source).name)
    if provided is not None:
        return Path(provided)
    raise SspError(f"FMU '{component.source}' not found (looked at {', '.join(tried)})",
                   path=structure.path, component=component.name)


def make_slave(structure, component, fmu_dirs, in_process=False, plugin=NO_PLUGIN, provide=True):
    """A slave for ``component``: the FMU, or (``in_process``) the plugin's in-process slave for it.

    ``provide``: let the plugin provide an FMU not found in ``fmu_dirs`` (:meth:`Plugin.provide_fmu`).
    """
    from .slaves import FmuSlave

    if component.type != FMU_MIME:
        raise SspError(f"component type {component.type!r} is not supported (FMUs only)",
                       path=structure.path, component=component.name)
    path = resolve_fmu(structure, component, fmu_dirs, plugin if provide else NO_PLUGIN)
    check_fmu_file(path)
    if not in_process:
        try:
            return FmuSlave(component.name, path)
        except CosimError:
            raise
        except Exception as e:  # fmpy raises plain Exceptions (a library that does not load, ...)
            raise FmuError(f"cannot load FMU: {e}", path=path, component=component.name) from None
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=False)
    slave = plugin.in_process_slave(component.name, path, md)
    if slave is None:
        raise SspError(f"no in-process model for {path.name} ({md.modelName}): in-process runs need a "
                       f"plugin that knows it (plugin: {plugin.name})", path=structure.path, component=component.name)
    slave.model_description = md
    return slave


def model_variables(slave):
    """``{name: fmpy ScalarVariable}`` of a slave's model description ({} when it has none)."""
    md = getattr(slave, "model_description", None)
    if md is None and getattr(slave, "path", None) is not None:
        from fmpy import read_model_description

        md = read_model_description(str(slave.path), validate=False)
    return {v.name: v for v in md.modelVariables} if md is not None else {}


def _fmu_name(slave):
    path = getattr(slave, "path", None)
    return Path(path).name if path is not None else slave.name


# -- parameter values -----------------------------------------------------------------------------

#: The FMI types a parameter value may have, by the type of the variable it sets.
_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
_TRUE, _FALSE = ("true", "1"), ("false", "0")


def convert_value(value, vtype):
    """``value`` as the Python value of an FMI variable of type ``vtype``; ValueError says why not.

    A string (from the command line) is parsed as that type: Real as a float, Integer and
    Enumeration as a whole number written without a fraction, Boolean as true/false/1/0 (any
    case), String as it is. A Python value must already be of the type (an int is taken for a
    Real). Real values must be finite.
    """
    kind = _KIND.get(vtype, vtype)
    if kind == "Real":
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ValueError("is not a number") from None
        elif isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError("is not a number")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError("is not a finite number")
        return value
    if kind == "Integer":
        if isinstance(value, str):
            try:
                value = int(value.strip(), 10)
            except ValueError:
                raise ValueError("is not a whole number") from None
        elif isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError("is not a whole number")
        value = int(value)
        if not -2 ** 31 <= value < 2 ** 31:
            raise ValueError("does not fit an FMI Integer (32 bits)")
        return value
    if kind == "Boolean":
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
            return value.strip().lower() in _TRUE
        raise ValueError("is not a Boolean (true, false, 1 or 0)")
    if kind == "String":
        if not isinstance(value, str):
            raise ValueError("is not a string")
        return value
    raise ValueError(f"cannot be given to a variable of type {vtype}")


def _bound(declared, vtype):
    """``(min, max)`` of a declared variable as floats (None where it declares none)."""
    def num(x):
        try:
            return float(x) if x is not None else None
        except (TypeError, ValueError):
            return None
    if declared is None or _KIND.get(vtype) not in ("Real", "Integer"):
        return None, None
    lo, hi = num(getattr(declared, "min", None)), num(getattr(declared, "max", None))
    dt = getattr(declared, "declaredType", None)
    if dt is not None:
        lo = lo if lo is not None else num(getattr(dt, "min", None))
        hi = hi if hi is not None else num(getattr(dt, "max", None))
    return lo, hi


def _shown(value, unit=None):
    text = repr(value) if isinstance(value, str) else f"{value:g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit else text


def _a(word):
    return f"an {word}" if word[0] in "AEIOU" else f"a {word}"


def parameter_problem(slave, declared, name, value):
    """``(converted value, problem or None)`` of one value bound or given for ``slave.name``.

    ``declared`` is :func:`model_variables` of the slave (for the ranges).
    """
    fmu = _fmu_name(slave)
    v = slave.variables.get(name)
    if v is None:
        close = difflib.get_close_matches(name, [n for n, x in slave.variables.items()
                                                  if x.causality in ("parameter", "input")], n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        return value, f"{fmu} has no variable '{name}'{hint}"
    if v.causality not in ("parameter", "input") or v.variability == "constant":
        return value, f"cannot be set: it is a {v.variability} {v.causality} of {fmu}"
    try:
        converted = convert_value(value, v.type)
    except ValueError as e:
        return value, f"value {value!r} {e} ({_a(v.type)} {v.causality} of {fmu})"
    lo, hi = _bound(declared.get(name), v.type)
    unit = v.unit if _KIND.get(v.type) == "Real" else None
    if lo is not None and converted < lo:
        return converted, f"value {_shown(converted, unit)} is below its minimum {_shown(lo, unit)} ({fmu})"
    if hi is not None and converted > hi:
        return converted, f"value {_shown(converted, unit)} is above its maximum {_shown(hi, unit)} ({fmu})"
    return converted, None


def bound_values(component):
    """``{name: (value, type, unit, origin file or 'inline')}`` of a component's bindings, later ones winning."""
    out = {}
    for b in component.bindings:
        origin = b.source if b.source is not None else "inline"
        for p in b.parameter_set.parameters:
            out[b.prefix + p.name] = (p.value, p.type, p.unit, origin)
    return out


def build_system(structure, fmu_dirs=None, in_process=False, overrides=None, plugin=NO_PLUGIN):
    """Slaves, links and parameters of a parsed structure, checked; returns a :class:`System`.

    Besides the wiring checks of :class:`orchestrator.system.System`: every declared connector
    must be a variable of its FMU with the same kind, type and (where both give one) unit;
    every bound value must be of its variable's type (an .ssv Real for an Integer variable is
    refused) and inside its min/max; every override (``{"component.variable": value}``, a
    string from the command line or a Python value) is converted to its variable's type and
    checked the same way. All problems of one kind are reported together.
    """
    from .system import Link, System

    # FMUs are provided (built on demand by the plugin) only where no folder was given explicitly
    provide = fmu_dirs is None
    fmu_dirs = plugin.fmu_dirs() if fmu_dirs is None else list(fmu_dirs)
    slaves = {c.name: make_slave(structure, c, fmu_dirs, in_process, plugin, provide) for c in structure.components}
    links = []
    for c in structure.connections:
        if c.start_element is None or c.end_element is None:
            raise SspError(f"connection {c}: connections to the system's own connectors are not supported yet",
                           path=structure.path)
        t = c.transformation
        links.append(Link(c.start_element, c.start_connector, c.end_element, c.end_connector,
                          t.factor if t else 1.0, t.offset if t else 0.0, getattr(c, "sample", None)))
    # Declared connectors must be variables of the FMU of the same kind, type and unit.
    problems = []
    for comp in structure.components:
        variables = slaves[comp.name].variables
        fmu = _fmu_name(slaves[comp.name])
        for con in comp.connectors:
            v = variables.get(con.name)
            where = f"connector '{comp.name}.{con.name}'"
            if v is None:
                problems.append(f"{where} is not a variable of {fmu}")
            elif con.kind in ("input", "output", "parameter") and v.causality != con.kind:
                problems.append(f"{where} is declared {con.kind} but {fmu} has it as {v.causality}")
            elif _KIND.get(v.type, v.type) != con.type:
                problems.append(f"{where} is declared {con.type} but {fmu} has it as {v.type}")
            elif con.unit and v.unit and con.unit != v.unit:
                problems.append(f"{where} is declared in {con.unit} but {fmu} gives it in {v.unit}")
    if problems:
        raise SspError("; ".join(problems), path=structure.path)
    parameters = {c.name: {} for c in structure.components}
    problems = []
    for comp in structure.components:
        slave = slaves[comp.name]
        declared = model_variables(slave)
        for name, (value, vtype, unit, origin) in bound_values(comp).items():
            v = slave.variables.get(name)
            if v is not None and _KIND.get(v.type, v.type) != vtype:
                problems.append((origin, comp.name, name, f"bound to {_a(vtype)} value, but {_fmu_name(slave)} "
                                 f"declares it {v.type}"))
                continue
            if v is not None and unit and v.unit and unit != v.unit:
                problems.append((origin, comp.name, name, f"bound in {unit}, but {_fmu_name(slave)} declares it "
                                 f"in {v.unit} (no conversion is made)"))
                continue
            converted, problem = parameter_problem(slave, declared, name, value)
            if problem:
                problems.append((origin, comp.name, name, problem))
            parameters[comp.name][name] = converted
    if problems:
        origin, comp, name, text = problems[0]
        more = f" ({len(problems) - 1} more problem(s) in the parameter bindings)" if len(problems) > 1 else ""
        where = structure.base_dir / origin if origin != "inline" else structure.path
        raise ConfigurationError(text + more, path=where, component=comp, variable=name)
    for key, value in (overrides or {}).items():
        comp, _, var = str(key).partition(".")
        if comp not in slaves or not var:
            names = ", ".join(slaves)
            raise ConfigurationError(f"override '{key}': no component '{comp}' (write component.variable; "
                                     f"the components are {names})")
        slave = slaves[comp]
        converted, problem = parameter_problem(slave, model_variables(slave), var, value)
        if problem:
            raise ConfigurationError(problem, component=comp, variable=var)
        parameters[comp][var] = converted
    return System(structure.name, slaves, links, parameters, structure.experiment.order,
                  path=structure.path)


# -- checks and what a run records ----------------------------------------------------------------

#: How far apart a tracking pair's two values may be at the start time, relative to the
#: reference (and at least absolute): two evaluations of the same start point by the same model
#: agree to rounding (1e-16), while a start point moved by one micrometre moves a Delta joint
#: angle by about 5e-6 rad, far above it.
START_TOLERANCE = 1e-9


def start_on_reference(tracking):
    """A check for :class:`Master`: each tracking pair's actual value starts at its reference.

    A system whose plant starts off its reference (a start pose given twice, and changed in
    one place only) would count the mismatch as tracking error: refuse it, naming both values.
    """
    def check(master):
        index, cache, units = master.system.column_index, master.cache, master.system.column_units
        off = []
        for pair in tracking:
            ref, act = cache[index[pair.reference]], cache[index[pair.actual]]
            if not abs(act - ref) <= START_TOLERANCE * max(1.0, abs(ref)):
                unit = f" {units.get(pair.actual)}" if units.get(pair.actual) else ""
                off.append(f"{pair.actual} = {act:.10g}{unit} but {pair.reference} = {ref:.10g}{unit}")
        if not off:
            return []
        more = f" ({len(off) - 1} more tracking pair(s) differ)" if len(off) > 1 else ""
        return [f"the system does not start on its reference: {off[0]}{more}; give both the same start"]
    return check


def _typed_start(v):
    """The start value of a slave variable as a Python value of its type (None if it has none)."""
    if v.start is None:
        return None
    try:
        return convert_value(v.start, v.type)
    except ValueError:
        return v.start


def parameter_table(structure, system, overrides=None):
    """Every parameter of every component: ``{component: {name: {value, unit, type, from}}}``.

    ``from`` is ``"override"``, the parameter set that bound it (its ``source``, or
    ``"inline"``), or ``"default"`` (the FMU's start value). Bound inputs (start values) are
    listed too. The values are those set (see :class:`ParameterReadback` for the read-back).
    """
    overrides = overrides or {}
    table = {}
    for comp in structure.components:
        slave = system.slaves[comp.name]
        bound = bound_values(comp)
        given = system.parameters.get(comp.name, {})
        rows = {}
        for name, v in slave.variables.items():
            if v.causality != "parameter" and name not in given:
                continue
            if f"{comp.name}.{name}" in overrides:
                origin = "override"
            elif name in bound:
                origin = bound[name][3]
            else:
                origin = "default"
            value = given[name] if name in given else _typed_start(v)
            rows[name] = {"value": value, "unit": v.unit or "", "type": v.type, "from": origin}
        table[comp.name] = rows
    return table


class ParameterReadback:
    """An observer reading every Real, Integer and Boolean parameter back from the FMU instances
    once initialization is done (its first observation), into ``table`` (:func:`parameter_table`).

    What an FMU holds after initialization is what it runs with; a value it changed (clamped,
    recomputed) is recorded as read, with the value set beside it (``"set"``). Slaves that are
    not FMUs, and String parameters, keep the value set.
    """

    def __init__(self, system, table):
        self.system = system
        self.table = table
        self.done = False

    def started(self, master):
        pass

    def observe(self, k, t, cache):
        if self.done:
            return
        self.done = True
        from .slaves import FmuSlave

        for comp, rows in self.table.items():
            slave = self.system.slaves[comp]
            if not isinstance(slave, FmuSlave):
                continue
            for vtype in ("Real", "Integer", "Boolean"):
                names = [n for n, r in rows.items() if _KIND.get(r["type"]) == vtype]
                if not names:
                    continue
                vrs = np.array([slave.variables[n].vr for n in names], dtype=np.uint32)
                buf = np.zeros(len(names))
                try:
                    slave.getter(vrs, buf, vtype)(t)
                except CosimError:  # an FMU that cannot say: keep the values set
                    continue
                for n, x in zip(names, buf.tolist()):
                    got = float(x) if vtype == "Real" else int(x) if vtype == "Integer" else bool(x)
                    row = rows[n]
                    if row["value"] != got and not (vtype == "Real" and row["value"] is None):
                        row["set"] = row["value"]
                    row["value"] = got
                    row["read_back"] = True

    def finished(self, master, error):
        pass


def sha256_of(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def input_files(source, structure, system):
    """The files a run reads and their sha256: the source, every parameter set, every FMU."""
    source = Path(source)
    files = {"source": {"path": str(source.resolve()), "sha256": sha256_of(structure.path if source.is_dir()
                                                                           else source)}}
    if structure.path is not None and Path(structure.path).resolve() != source.resolve():
        files["ssd"] = {"path": Path(structure.path).name, "sha256": sha256_of(structure.path)}
    ssv = {}
    for comp in structure.components:
        for b in comp.bindings:
            p = b.parameter_set.path
            if b.source is not None and p is not None:
                ssv[b.source] = sha256_of(p)
    files["ssv"] = ssv
    files["fmus"] = {name: {"path": str(Path(s.path).resolve()), "sha256": s.sha256 or sha256_of(s.path)}
                     for name, s in system.slaves.items() if getattr(s, "path", None) is not None}
    return files


def git_state(path=None):
    """``{"commit", "dirty", "root"}`` of the git checkout holding ``path`` (default: this package), or None."""
    folder = Path(path) if path is not None else Path(__file__).resolve().parent
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}  # never take the index lock of a busy checkout

    def git(*args):
        return subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=20,
                              env=env, check=True).stdout.strip()
    try:
        root = git("rev-parse", "--show-toplevel")
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain"))
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": dirty, "root": root}


def _versions(plugin):
    import fmpy
    import lxml.etree

    from . import __version__

    out = {"orchestrator": __version__, "python": platform.python_version(), "numpy": np.__version__,
           "fmpy": fmpy.__version__, "lxml": ".".join(map(str, lxml.etree.LXML_VERSION))}
    try:
        import matplotlib

        out["matplotlib"] = matplotlib.__version__
    except ImportError:
        pass
    out.update(plugin.versions())
    return out


@dataclass
class RunResult:
    """What a run produced. ``completed`` is False when it stopped on an error."""

    system: str
    recorder: Recorder
    metrics: list
    meta: dict
    out_dir: Path = None
    files: dict = field(default_factory=dict)
    tracking: tuple = ()
    monitor: TrackingMonitor = None

    @property
    def completed(self):
        return self.recorder.completed

    @property
    def columns(self):
        """The recorded columns, ``time`` first."""
        return self.recorder.columns

    def unit(self, name):
        """The unit of a recorded column ('' when it has none)."""
        return self.recorder.units[self.recorder.columns.index(name)]

    def series(self, name):
        """``(t, values)`` of a column for a figure: bounded (each bin's min and max kept)."""
        return self.recorder.envelope.series(self.recorder.columns.index(name))

    def metrics_dict(self):
        return {m.name: {"rmse": m.rmse, "peak": m.peak, "unit": m.unit} for m in self.metrics}


def _clear_old_outputs(out_dir):
    """Remove what an earlier run wrote into ``out_dir`` (its listed files, inside the folder only)."""
    old = out_dir / "metadata.json"
    listed = []
    try:
        listed = list(json.loads(old.read_text()).get("outputs", {}).values())
    except (OSError, ValueError, AttributeError):
        pass
    for name in list(OUTPUT_FILES) + [Path(p).name for p in listed if isinstance(p, str)]:
        target = out_dir / name
        if target.is_file() and target.parent == out_dir:
            target.unlink()


def simulate(source, *, step=None, stop=None, start=None, algorithm=None, parameters=None,
             out_dir=None, fmu_dirs=None, in_process=False, progress=False, plot=True, every=1,
             plugin=NO_PLUGIN, check_finite=True, expected_files=None):
    """Run a system and return its :class:`RunResult`.

    Parameters
    ----------
    source : path-like
        ``.ssd``, folder with ``SystemStructure.ssd``, or ``.ssp``.
    step, stop, start : float, optional
        Override the default experiment.
    algorithm : {'gauss-seidel', 'jacobi'}, optional
        Override the system's choice.
    parameters : dict, optional
        ``{"component.variable": value}`` applied after the parameter bindings; a string is
        converted to the variable's type (:func:`convert_value`).
    out_dir : path-like, optional
        Where to write ``results.csv`` (streamed), ``metadata.json`` and the figures; nothing
        is written when None, and the table is then kept in memory.
    fmu_dirs : sequence of path-like, optional
        Where to look for FMUs not found beside the system file (default: the plugin's).
    in_process : bool
        Run the plugin's in-process models instead of the FMUs (same master, same wiring).
    progress : bool
        Show a progress bar on stderr.
    plot : bool
        Write the figures (when ``out_dir`` is given and something was recorded).
    every : int
        Record every ``every``-th step; the metrics use what is recorded.
    plugin : orchestrator.plugin.Plugin, optional
        The domain's extension point (FMU folders, in-process models, figures); none by default.
    check_finite : bool
        Stop at the first output that is NaN or infinite (:class:`orchestrator.recorder.FiniteCheck`).
    expected_files : dict, optional
        The ``files`` of an earlier run's metadata: refuse to run if any of them changed
        (:func:`repeat_arguments`).

    Returns
    -------
    RunResult
        With the recorder (its table in memory, or read back from the CSV file), the tracking
        metrics (computed as the run went) and the metadata.

    Raises
    ------
    UsageError, OutputError, SspError, ConfigurationError, FmuError, CosimError
        On bad input or a failed run; with ``out_dir``, what was recorded is on disk first,
        and the error carries the result as ``run_result``.
    """
    every = check_every(every)
    source = resolve_source(source, plugin)
    if algorithm is not None and algorithm not in ALGORITHMS:
        raise UsageError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
    created = prepare_output(out_dir) if out_dir is not None else False
    out_dir = Path(out_dir) if out_dir is not None else None
    started = False
    try:
        with ssp.open_ssp(source) as ssd_path:
            structure = ssp.read_ssd(ssd_path)
            exp = structure.experiment
            step = step if step is not None else exp.step_size
            start = start if start is not None else exp.start_time
            stop = stop if stop is not None else exp.stop_time
            algorithm = algorithm or exp.algorithm
            if step is None:
                raise SspError("no step size: give --step or the OSP FixedStepAlgorithm annotation",
                               path=structure.path)
            if stop is None:
                raise SspError("no stop time: give --stop or DefaultExperiment stopTime", path=structure.path)
            start, stop, step = check_interval(start, stop, step)
            system = build_system(structure, fmu_dirs, in_process, parameters, plugin)
            files = input_files(source, structure, system)
            if expected_files is not None:
                check_files(expected_files, files)
            recorder = Recorder(every, stream=out_dir / "results.csv" if out_dir is not None else None)
            monitor = TrackingMonitor(exp.tracking, ("time",) + tuple(system.columns))
            recorder.listeners.append(monitor)
            table = parameter_table(structure, system, parameters)
            observers = ([FiniteCheck()] if check_finite else []) + [recorder, ParameterReadback(system, table)]
            if progress:
                observers.append(Progress(True, structure.name))
            master = Master(system, step, start, stop, algorithm, observers,
                            checks=[start_on_reference(exp.tracking)] if exp.tracking else [])
            meta = {
                "system": structure.name, "source": str(Path(source).resolve()), "algorithm": algorithm,
                "step": step, "start": start, "stop": stop, "steps": master.n_steps, "every": every,
                "in_process": in_process, "check_finite": check_finite,
                "gauss_seidel_order": list(system.gauss_seidel_order),
                "sampled_elements": sorted(system.sampled),
                "sampling": system.describe_samples(algorithm),
                "resolution": [f"{s.slave}: {', '.join(s.outputs)}" for s in system.resolution_stages],
                "parameter_overrides": {k: system.parameters[k.partition(".")[0]][k.partition(".")[2]]
                                        for k in (parameters or {})},
                "parameter_values": "read back from the FMU instances after initialization (Real, Integer, "
                                    "Boolean); String parameters and in-process slaves: the value set",
                "parameters": table,
                "columns": dict(zip(("time",) + tuple(system.columns),
                                    ("s",) + tuple(system.column_units.get(c, "") for c in system.columns))),
                "files": files, "git": git_state(), "versions": _versions(plugin),
                "platform": platform.platform(),
                "fmus": {name: {"path": str(s.path), "generation_tool": s.generation_tool,
                                "sha256": files["fmus"][name]["sha256"]}
                         for name, s in system.slaves.items() if getattr(s, "path", None) is not None},
            }
            if out_dir is not None:
                _clear_old_outputs(out_dir)
                # Written now and again at the end: a process killed outright leaves "running"
                # beside the rows streamed so far.
                _write_json(out_dir / "metadata.json", {**meta, "status": "running"})
            started = True
            t0 = _time.perf_counter()
            error = None
            try:
                master.run()
            except BaseException as e:
                error = e
                raise
            finally:
                result = _finish(structure, recorder, monitor, meta, error, _time.perf_counter() - t0)
                if error is not None:
                    try:
                        error.run_result = result
                    except AttributeError:
                        pass
                if out_dir is not None:
                    _write(result, out_dir, plot, plugin)
    finally:
        if not started and created and out_dir is not None:
            _remove_if_empty(out_dir)
    return result


def _finish(structure, recorder, monitor, meta, error, elapsed):
    meta["elapsed_s"] = round(elapsed, 3)
    meta["completed"] = recorder.completed
    if recorder.completed:
        meta["status"] = "completed"
    elif isinstance(error, (Interrupted, KeyboardInterrupt)):
        meta["status"] = "interrupted"
    else:
        meta["status"] = "failed"
    meta["stopped_at"] = recorder.stopped_at
    meta["rows"] = recorder.rows
    meta["last_recorded_time"] = recorder.last_time
    meta["error"] = None if error is None else (str(error) or type(error).__name__)
    result = RunResult(structure.name, recorder, monitor.results(), meta, tracking=structure.experiment.tracking,
                       monitor=monitor)
    meta["metrics"] = result.metrics_dict()
    return result


def _write_json(path, data):
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
    os.replace(tmp, path)


def _write(result, out_dir, plot, plugin):
    rec = result.recorder
    result.out_dir = out_dir
    result.files["csv"] = out_dir / "results.csv"  # streamed by the recorder
    plot_error = None
    if plot and rec.rows > 1:
        from .plot import tracking_figures

        status = "" if rec.completed else f" (stopped at t = {rec.stopped_at:.6g} s)"
        try:
            result.files.update(tracking_figures(result, out_dir, status))
            result.files.update(plugin.plots(result, out_dir) or {})
        except Exception as e:  # a figure that fails must not lose the metadata
            plot_error = e
            result.meta["plot_error"] = f"{type(e).__name__}: {e}"
    result.files["metadata"] = out_dir / "metadata.json"
    result.meta["outputs"] = {k: Path(v).name for k, v in result.files.items()}
    _write_json(out_dir / "metadata.json", result.meta)
    if plot_error is not None and rec.completed:
        raise CosimError(f"the run completed, but a figure failed: {plot_error}", path=out_dir) from plot_error


# -- repeating a run ------------------------------------------------------------------------------


def check_files(expected, actual):
    """Refuse to repeat a run whose input files changed: ``expected`` and ``actual`` as :func:`input_files`."""
    def differ(what, then, now):
        raise UsageError(f"cannot repeat the run: {what} changed since (sha256 {then[:12]}... then, "
                         f"{now[:12] + '...' if now else 'missing'} now)")
    src_then, src_now = expected.get("source", {}), actual["source"]
    if src_then.get("sha256") != src_now["sha256"]:
        differ(src_now["path"], src_then.get("sha256", "?"), src_now["sha256"])
    for name, sha in (expected.get("ssv") or {}).items():
        now = actual["ssv"].get(name)
        if now != sha:
            differ(f"parameter set {name}", sha, now)
    for comp, f in (expected.get("fmus") or {}).items():
        now = actual["fmus"].get(comp, {}).get("sha256")
        if now != f.get("sha256"):
            differ(f"the FMU of '{comp}' ({f.get('path')})", f.get("sha256", "?"), now)


def repeat_arguments(metadata_path):
    """The keyword arguments of :func:`simulate` that run again what ``metadata_path`` records.

    The same source, interval, step, algorithm, recording interval, overrides (typed as they
    were applied) and FMU files (their folders are searched first); ``expected_files`` makes
    the run refuse to start if the system file, a parameter set or an FMU changed since.
    """
    path = Path(metadata_path)
    try:
        meta = json.loads(path.read_text())
    except FileNotFoundError:
        raise UsageError("no such file", path=path) from None
    except (OSError, ValueError) as e:
        raise UsageError(f"not the metadata.json of a run: {e}", path=path) from None
    need = ("source", "step", "start", "stop", "algorithm", "files", "parameter_overrides")
    missing = [k for k in need if not isinstance(meta, dict) or k not in meta]
    if missing:
        raise UsageError(f"not the metadata.json of a run: no {', '.join(missing)}", path=path)
    fmu_dirs = list(dict.fromkeys(str(Path(f["path"]).parent) for f in meta["files"].get("fmus", {}).values()))
    return dict(source=meta["source"], step=meta["step"], start=meta["start"], stop=meta["stop"],
                algorithm=meta["algorithm"], parameters=meta["parameter_overrides"],
                every=meta.get("every", 1), in_process=meta.get("in_process", False),
                check_finite=meta.get("check_finite", True), fmu_dirs=fmu_dirs,
                expected_files=meta["files"])
