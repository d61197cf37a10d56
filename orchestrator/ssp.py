"""SSP 1.0 file layer: read, check and write system structures (.ssd, .ssv, .ssp).

This module turns System Structure and Parameterization (SSP 1.0) files into plain,
immutable data and back. It holds no simulation state: the master algorithm builds its run
state from the objects returned here.

Layers
------
1. XML: every file is parsed with a hardened lxml parser (no entity expansion, no DTD, no
   network) and documents with a ``DOCTYPE`` are refused.
2. Schema: the document is validated against the SSP 1.0 XSDs shipped with fmpy before any of
   its content is used; every schema error is reported with its line number.
3. Semantics: names are resolved (components, connectors, parameter sets, tracking errors,
   the execution order) and what this tool does not support yet is refused by name rather than
   ignored.

Annotations
-----------
Two annotations in ``ssd:DefaultExperiment/ssd:Annotations`` are understood:

* ``com.opensimulationplatform``: ``osp:Algorithm/osp:FixedStepAlgorithm/@baseStepSize``, the
  fixed communication step (the same annotation libcosim reads).
* ``org.deltacosim.experiment``: ``dc:Experiment`` with the master algorithm
  (``gauss-seidel`` or ``jacobi``), an optional execution ``order`` and ``dc:TrackingError``
  metrics.

Other annotations are ignored. Writers declare the ``osp`` and ``dc`` namespaces on the root
element (libcosim rejects the file otherwise).

Errors
------
Every problem is an :class:`~orchestrator.errors.SspError`. :func:`validate` returns the
problems as a list of ``"file:line: message"`` strings instead of raising.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import hashlib
import math
import os
import re
import stat
import tempfile
import threading
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator, Mapping
from urllib.parse import quote, unquote, urlsplit

from lxml import etree

from .errors import SspError

__all__ = [
    "Connector",
    "ParameterValue",
    "ParameterSet",
    "ParameterBinding",
    "LinearTransformation",
    "Connection",
    "Component",
    "TrackingError",
    "Experiment",
    "SystemStructure",
    "read_ssd",
    "read_ssv",
    "write_ssd",
    "write_ssv",
    "validate",
    "open_ssp",
    "pack_ssp",
    "schema_dir",
    "SSD_NS",
    "SSC_NS",
    "SSV_NS",
    "OSP_NS",
    "DC_NS",
    "MAX_UNCOMPRESSED_SIZE",
]

# --------------------------------------------------------------------------------------------
# Namespaces and constants
# --------------------------------------------------------------------------------------------

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB_NS = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
DC_NS = "urn:deltacosim:ssp:1"

OSP_ANNOTATION = "com.opensimulationplatform"
DC_ANNOTATION = "org.deltacosim.experiment"

FMU_MIME_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_MIME_TYPE = "application/x-ssp-parameter-set"
SSD_FILE_NAME = "SystemStructure.ssd"

#: Largest total uncompressed size of an .ssp archive that :func:`open_ssp` extracts (bytes).
MAX_UNCOMPRESSED_SIZE = 2 * 1024 ** 3

CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter", "inout")
TYPES = ("Real", "Integer", "Boolean", "String")
ALGORITHMS = ("gauss-seidel", "jacobi")
RAD_TO_DEG = 57.29577951308232

_PREFIXES = {SSD_NS: "ssd", SSC_NS: "ssc", SSV_NS: "ssv", SSM_NS: "ssm", SSB_NS: "ssb",
             OSP_NS: "osp", DC_NS: "dc"}
_SSD_NSMAP = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS, "dc": DC_NS}
_SSV_NSMAP = {"ssv": SSV_NS, "ssc": SSC_NS}

_SSD_SCHEMA = "SystemStructureDescription.xsd"
_SSV_SCHEMA = "SystemStructureParameterValues.xsd"


def _q(ns: str, local: str) -> str:
    return f"{{{ns}}}{local}"


def _ssd(local):
    return _q(SSD_NS, local)


def _ssc(local):
    return _q(SSC_NS, local)


def _ssv(local):
    return _q(SSV_NS, local)


def _osp(local):
    return _q(OSP_NS, local)


def _dc(local):
    return _q(DC_NS, local)


# --------------------------------------------------------------------------------------------
# Data model
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Connector:
    """A connector of a component or of the system.

    Parameters
    ----------
    name : str
        Connector name; for a component it matches an FMU variable name.
    kind : str
        One of ``"input"``, ``"output"``, ``"parameter"``, ``"calculatedParameter"``,
        ``"inout"``.
    type : str, optional
        ``"Real"`` (default), ``"Integer"``, ``"Boolean"`` or ``"String"``. An
        ``ssc:Enumeration`` connector is read as ``"Integer"``; a connector without a type
        element is read as ``"Real"``.
    unit : str or None, optional
        Unit name (``ssc:Real/@unit``), Real connectors only.
    description : str or None, optional
        Human-readable description.
    """

    name: str
    kind: str
    type: str = "Real"
    unit: str | None = None
    description: str | None = None

    def __post_init__(self):
        if self.kind not in CONNECTOR_KINDS:
            raise ValueError(f"connector '{self.name}': kind must be one of {CONNECTOR_KINDS}, "
                             f"not {self.kind!r}")
        if self.type not in TYPES:
            raise ValueError(f"connector '{self.name}': type must be one of {TYPES}, not {self.type!r}")


@dataclass(frozen=True)
class ParameterValue:
    """One parameter of a parameter set.

    Parameters
    ----------
    name : str
        Parameter name (before any binding prefix).
    type : str
        ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``.
    value : float, int, bool or str
        The value, of the Python type matching `type` (an int given for a Real is converted
        to float).
    unit : str or None, optional
        Unit of a Real value.
    """

    name: str
    type: str
    value: float | int | bool | str
    unit: str | None = None

    def __post_init__(self):
        v = self.value
        if self.type == "Real":
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"parameter '{self.name}': Real value must be a number, not {v!r}")
            object.__setattr__(self, "value", float(v))
        elif self.type == "Integer":
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"parameter '{self.name}': Integer value must be an int, not {v!r}")
        elif self.type == "Boolean":
            if not isinstance(v, bool):
                raise ValueError(f"parameter '{self.name}': Boolean value must be a bool, not {v!r}")
        elif self.type == "String":
            if not isinstance(v, str):
                raise ValueError(f"parameter '{self.name}': String value must be a str, not {v!r}")
        else:
            raise ValueError(f"parameter '{self.name}': type must be one of {TYPES}, not {self.type!r}")


@dataclass(frozen=True)
class ParameterSet:
    """A named set of parameter values (an .ssv file or an inline ``ssv:ParameterSet``).

    Parameters
    ----------
    name : str
        The ``name`` attribute of ``ssv:ParameterSet``.
    parameters : tuple of ParameterValue
        The parameters, in file order; names are unique.
    path : pathlib.Path or None, optional
        The file it was read from; None for an inline set. Not part of equality.
    """

    name: str
    parameters: tuple[ParameterValue, ...] = ()
    path: Path | None = field(default=None, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "parameters", tuple(self.parameters))
        if self.path is not None:
            object.__setattr__(self, "path", Path(self.path))

    def as_dict(self) -> dict[str, float | int | bool | str]:
        """Return the values by parameter name.

        Returns
        -------
        dict
            ``{name: value}`` in file order.
        """
        return {p.name: p.value for p in self.parameters}


@dataclass(frozen=True)
class ParameterBinding:
    """A parameter set bound to a component.

    Parameters
    ----------
    source : str or None
        The ``source`` URI as written in the .ssd (relative to the .ssd's folder); None when
        the values are inline (``ssd:ParameterValues``).
    prefix : str
        The binding's ``prefix`` attribute (``""`` if absent). SSP prepends it to every
        parameter name before matching the names against connectors/variables.
    parameter_set : ParameterSet
        The parsed parameter set.
    """

    source: str | None
    prefix: str
    parameter_set: ParameterSet

    def as_dict(self) -> dict[str, float | int | bool | str]:
        """Return the values keyed by prefixed name (``prefix + name``).

        Returns
        -------
        dict
            ``{prefix + name: value}``.
        """
        return {self.prefix + p.name: p.value for p in self.parameter_set.parameters}


@dataclass(frozen=True)
class LinearTransformation:
    """``ssc:LinearTransformation`` on a connection: ``end = factor * start + offset``.

    Parameters
    ----------
    factor : float, optional
    offset : float, optional
    """

    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Connection:
    """A connection from ``start_element.start_connector`` to ``end_element.end_connector``.

    Parameters
    ----------
    start_element, end_element : str or None
        Component name, or None for a connector of the system itself.
    start_connector, end_connector : str
        Connector names.
    transformation : LinearTransformation or None, optional
        Optional linear transformation.
    """

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    transformation: LinearTransformation | None = None

    def __str__(self):
        def end(element, connector):
            return connector if element is None else f"{element}.{connector}"
        return f"{end(self.start_element, self.start_connector)} -> {end(self.end_element, self.end_connector)}"


@dataclass(frozen=True)
class Component:
    """An FMU component of the system.

    Parameters
    ----------
    name : str
        Unique name within the system.
    source : str
        The ``source`` URI as written (relative to the .ssd's folder).
    type : str
        MIME type; only ``application/x-fmu-sharedlibrary`` is supported.
    connectors : tuple of Connector
        The component's connectors.
    bindings : tuple of ParameterBinding
        Parameter bindings, in file order (later bindings override earlier ones).
    implementation : str, optional
        ``"CoSimulation"`` (the SSP default ``"any"`` is read as ``"CoSimulation"``).
    """

    name: str
    source: str
    type: str = FMU_MIME_TYPE
    connectors: tuple[Connector, ...] = ()
    bindings: tuple[ParameterBinding, ...] = ()
    implementation: str = "CoSimulation"

    def __post_init__(self):
        object.__setattr__(self, "connectors", tuple(self.connectors))
        object.__setattr__(self, "bindings", tuple(self.bindings))

    def connector(self, name: str) -> Connector:
        """Return the connector called `name`.

        Raises
        ------
        SspError
            If the component has no such connector.
        """
        for c in self.connectors:
            if c.name == name:
                return c
        raise SspError("no such connector", component=self.name, variable=name)

    def parameters(self) -> dict[str, float | int | bool | str]:
        """Return the bound parameter values by prefixed name, later bindings winning.

        Returns
        -------
        dict
        """
        values = {}
        for binding in self.bindings:
            values.update(binding.as_dict())
        return values


@dataclass(frozen=True)
class TrackingError:
    """A tracking-error metric, ``(actual - reference) * factor`` shown in `display_unit`.

    Parameters
    ----------
    name : str
        Label of the metric.
    reference, actual : str
        ``"component.variable"`` references to component connectors.
    display_unit : str, optional
        Unit shown to the user (default ``"deg"``).
    factor : float, optional
        Conversion factor from the variables' unit to `display_unit` (default rad to deg).
    """

    name: str
    reference: str
    actual: str
    display_unit: str = "deg"
    factor: float = RAD_TO_DEG


@dataclass(frozen=True)
class Experiment:
    """Experiment settings from ``ssd:DefaultExperiment`` and its annotations.

    Parameters
    ----------
    start_time : float, optional
    stop_time : float or None, optional
    step_size : float or None, optional
        Fixed communication step (OSP ``baseStepSize``).
    algorithm : str, optional
        ``"gauss-seidel"`` (default) or ``"jacobi"``.
    order : tuple of str or None, optional
        Execution order of the components, None if not given.
    tracking : tuple of TrackingError, optional
    """

    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str = "gauss-seidel"
    order: tuple[str, ...] | None = None
    tracking: tuple[TrackingError, ...] = ()

    def __post_init__(self):
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, not {self.algorithm!r}")
        if self.order is not None:
            object.__setattr__(self, "order", tuple(self.order))
        object.__setattr__(self, "tracking", tuple(self.tracking))


@dataclass(frozen=True)
class SystemStructure:
    """A parsed system structure description (.ssd).

    Parameters
    ----------
    name : str
        ``name`` of ``ssd:SystemStructureDescription``.
    path : pathlib.Path or None
        The .ssd file it was read from.
    base_dir : pathlib.Path
        Folder against which relative sources are resolved (the .ssd's folder).
    system_name : str
        ``name`` of the top-level ``ssd:System``.
    components : tuple of Component
    connections : tuple of Connection
    connectors : tuple of Connector
        Connectors of the system itself.
    experiment : Experiment
    version : str, optional
        SSD version attribute.
    """

    name: str
    path: Path | None
    base_dir: Path
    system_name: str
    components: tuple[Component, ...] = ()
    connections: tuple[Connection, ...] = ()
    connectors: tuple[Connector, ...] = ()
    experiment: Experiment = field(default_factory=Experiment)
    version: str = "1.0"

    def __post_init__(self):
        object.__setattr__(self, "components", tuple(self.components))
        object.__setattr__(self, "connections", tuple(self.connections))
        object.__setattr__(self, "connectors", tuple(self.connectors))
        if self.path is not None:
            object.__setattr__(self, "path", Path(self.path))
        object.__setattr__(self, "base_dir", Path(self.base_dir))

    def component(self, name: str) -> Component:
        """Return the component called `name`.

        Raises
        ------
        SspError
            If there is no such component.
        """
        for c in self.components:
            if c.name == name:
                return c
        raise SspError(f"no component named '{name}' in system '{self.system_name}'",
                       path=self.path, component=name)

    def connector(self, element: str | None, name: str) -> Connector:
        """Return connector `name` of component `element` (None: of the system).

        Raises
        ------
        SspError
            If the component or connector does not exist.
        """
        if element is None:
            for c in self.connectors:
                if c.name == name:
                    return c
            raise SspError(f"system '{self.system_name}' has no connector '{name}'",
                           path=self.path, variable=name)
        return self.component(element).connector(name)

    def source_path(self, name: str) -> Path:
        """Return the file a component's ``source`` refers to, resolved against `base_dir`.

        Raises
        ------
        SspError
            If there is no such component or the source is not a relative file reference.
        """
        comp = self.component(name)
        resolved = _resolve_relative(self.base_dir, comp.source)
        if resolved is None:
            raise SspError(f"source '{comp.source}' is not a relative file reference "
                           "(URI schemes are not supported yet)", path=self.path, component=name)
        return resolved


# --------------------------------------------------------------------------------------------
# Problems, XML parsing and schema validation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Problem:
    path: str
    line: int | None
    message: str
    component: str | None = None
    variable: str | None = None

    def __str__(self):
        where = f"{self.path}:{self.line}" if self.line else self.path
        return f"{where}: {self.message}"


def _unique(problems):
    """The problems in order, each once (an .ssv bound by several components is read once each)."""
    return list(dict.fromkeys(problems))


def _error(problems: list[_Problem], path) -> SspError:
    """Build one SspError for the problems (a single problem keeps its component/variable)."""
    problems = _unique(problems)
    if len(problems) == 1:
        p = problems[0]
        msg = f"line {p.line}: {p.message}" if p.line else p.message
        err = SspError(msg, path=p.path, component=p.component, variable=p.variable)
    else:
        lines = "\n".join(f"  {p}" for p in problems)
        err = SspError(f"{len(problems)} problems:\n{lines}", path=path)
    err.problems = tuple(str(p) for p in problems)
    return err


def _short(text: str) -> str:
    """Replace ``{namespace}`` in lxml messages by the usual SSP prefixes."""
    for ns, prefix in _PREFIXES.items():
        text = text.replace(f"{{{ns}}}", f"{prefix}:")
    return text


def _label(el) -> str:
    return _short(el.tag)


def _children(el):
    """Child elements (no comments or processing instructions)."""
    return [c for c in el if isinstance(c.tag, str)]


def _parser() -> etree.XMLParser:
    # A new parser per document: lxml parsers are not to be shared between threads.
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                           huge_tree=False, remove_blank_text=False)


def _parse(path: Path, problems: list[_Problem]):
    """Parse `path` with the hardened parser; return the root element or None."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        problems.append(_Problem(str(path), None, "file not found"))
        return None
    except OSError as e:
        problems.append(_Problem(str(path), None, f"cannot read file: {e.strerror or e}"))
        return None
    try:
        root = etree.fromstring(data, _parser(), base_url=str(path))
    except etree.XMLSyntaxError as e:
        msg = getattr(e, "msg", None) or str(e)
        problems.append(_Problem(str(path), e.lineno or None, f"not well-formed XML: {msg}"))
        return None
    docinfo = root.getroottree().docinfo
    if docinfo.doctype or docinfo.internalDTD is not None or docinfo.externalDTD is not None:
        problems.append(_Problem(str(path), None, "DOCTYPE declarations (DTDs, entities) are "
                                                 "not allowed in SSP files; refused"))
        return None
    return root


def schema_dir() -> Path:
    """Folder of the SSP 1.0 XSDs shipped by fmpy (used for all validation).

    Returns
    -------
    pathlib.Path
    """
    import fmpy

    return Path(fmpy.__file__).parent / "ssp" / "schema"


_schema_lock = threading.Lock()


@functools.lru_cache(maxsize=None)
def _schema(filename: str) -> etree.XMLSchema:
    path = schema_dir() / filename
    try:
        return etree.XMLSchema(etree.parse(str(path), _parser()))
    except (OSError, etree.XMLSyntaxError, etree.XMLSchemaParseError) as e:
        raise SspError(f"cannot load the SSP 1.0 schema: {e}", path=path) from e


def _schema_problems(root, filename: str, path: str) -> list[_Problem]:
    """Validate the element tree under `root` against schema `filename`."""
    schema = _schema(filename)
    with _schema_lock:  # XMLSchema.error_log is shared state
        ok = schema.validate(etree.ElementTree(root))
        log = list(schema.error_log)
    if ok:
        return []
    return [_Problem(path, e.line or None, "schema: " + _short(e.message)) for e in log]


# --------------------------------------------------------------------------------------------
# Value parsing helpers
# --------------------------------------------------------------------------------------------


def _double(text: str) -> float:
    """Parse an xs:double (schema-valid text)."""
    return float(text.strip())


def _boolean(text: str) -> bool:
    return text.strip() in ("true", "1")


def _fmt_double(x: float) -> str:
    """Format a float as the shortest xs:double that round-trips."""
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(x)


def _resolve_relative(base_dir: Path, uri: str) -> Path | None:
    """Resolve a relative URI reference against `base_dir`; None for absolute URIs."""
    parts = urlsplit(uri)
    if parts.scheme or parts.netloc or parts.query or parts.fragment or not parts.path:
        return None
    return Path(base_dir) / unquote(parts.path)


# --------------------------------------------------------------------------------------------
# .ssv
# --------------------------------------------------------------------------------------------


def _parameter_set_from(el, path: str, file_path: Path | None, problems) -> ParameterSet | None:
    """Build a ParameterSet from a schema-valid ``ssv:ParameterSet`` element."""
    params = []
    seen = set()
    ok = True
    for p_el in _children(el.find(_ssv("Parameters"))):
        name = p_el.get("name")
        if name in seen:
            problems.append(_Problem(path, p_el.sourceline, f"duplicate parameter name '{name}'",
                                     variable=name))
            ok = False
            continue
        seen.add(name)
        v_el = next(c for c in _children(p_el) if c.tag != _ssv("Annotations"))
        local = etree.QName(v_el).localname
        text = v_el.get("value")
        if local == "Real":
            params.append(ParameterValue(name, "Real", _double(text), v_el.get("unit")))
        elif local == "Integer":
            params.append(ParameterValue(name, "Integer", int(text.strip())))
        elif local == "Boolean":
            params.append(ParameterValue(name, "Boolean", _boolean(text)))
        elif local == "String":
            params.append(ParameterValue(name, "String", text))
        else:
            problems.append(_Problem(path, v_el.sourceline,
                                     f"parameter '{name}': {_label(v_el)} parameters are not "
                                     "supported yet", variable=name))
            ok = False
    if not ok:
        return None
    return ParameterSet(el.get("name"), tuple(params), file_path)


def _load_ssv(path: Path, problems: list[_Problem]) -> ParameterSet | None:
    path = Path(path)
    root = _parse(path, problems)
    if root is None:
        return None
    schema_problems = _schema_problems(root, _SSV_SCHEMA, str(path))
    if schema_problems:
        problems.extend(schema_problems)
        return None
    return _parameter_set_from(root, str(path), path, problems)


def read_ssv(path) -> ParameterSet:
    """Read and validate a parameter values file (.ssv).

    Parameters
    ----------
    path : str or os.PathLike
        The .ssv file.

    Returns
    -------
    ParameterSet
        With `path` set to `path`.

    Raises
    ------
    SspError
        If the file is missing, not well-formed, schema-invalid or uses unsupported
        parameter types (Enumeration, Binary); the message lists every problem with its line.
    """
    problems: list[_Problem] = []
    pset = _load_ssv(Path(path), problems)
    if problems:
        raise _error(problems, path)
    return pset


# --------------------------------------------------------------------------------------------
# .ssd reading
# --------------------------------------------------------------------------------------------


class _SsdReader:
    """Semantic reading of a schema-valid .ssd tree; collects problems instead of raising."""

    def __init__(self, path: Path, root):
        self.path = path
        self.where = str(path)
        self.base_dir = path.parent
        self.root = root
        self.problems: list[_Problem] = []
        self.failed: set[str] = set()  # components with problems of their own

    def problem(self, el, message, component=None, variable=None):
        line = el.sourceline if el is not None else None
        self.problems.append(_Problem(self.where, line, message, component, variable))

    def unsupported(self, el, what=None, hint=""):
        what = what or _label(el)
        self.problem(el, f"{what} is not supported yet{hint}")

    # -- structure ---------------------------------------------------------------------

    def read(self) -> SystemStructure | None:
        root = self.root
        system_el = root.find(_ssd("System"))
        system_name = system_el.get("name")
        connectors = ()
        components: list[tuple[etree._Element, Component]] = []
        connection_els = []
        for child in _children(system_el):
            local = etree.QName(child).localname
            if local == "Connectors":
                connectors = self.connectors(child, None)
            elif local == "ParameterBindings":
                self.unsupported(child, f"ssd:ParameterBindings on the system '{system_name}'",
                                 "; bind parameter sets to the components")
            elif local == "Elements":
                for el in _children(child):
                    el_local = etree.QName(el).localname
                    if el_local == "Component":
                        comp = self.component(el)
                        if comp is not None:
                            components.append((el, comp))
                        else:
                            self.failed.add(el.get("name"))
                    elif el_local == "System":
                        self.unsupported(el, f"nested ssd:System '{el.get('name')}'")
                    else:
                        self.unsupported(el, f"{_label(el)} '{el.get('name')}'")
            elif local == "Connections":
                connection_els = _children(child)
            elif local == "SignalDictionaries":
                self.unsupported(child)
            elif local == "Annotations":
                self.misplaced_annotations(child)
        comps = {}
        for el, c in components:
            if c.name in comps or c.name in self.failed:
                self.problem(el, f"duplicate component name '{c.name}'", component=c.name)
            comps[c.name] = c
        components = [c for _, c in components]
        self.components = comps
        self.system_connectors = {c.name: c for c in connectors}
        self.system_name = system_name
        connections = [c for c in (self.connection(el) for el in connection_els) if c is not None]

        root_annotations = root.find(_ssd("Annotations"))
        if root_annotations is not None:
            self.misplaced_annotations(root_annotations)
        exp_el = root.find(_ssd("DefaultExperiment"))
        experiment = self.experiment(exp_el) if exp_el is not None else Experiment()
        if self.problems or experiment is None:
            return None
        return SystemStructure(
            name=root.get("name"), path=self.path, base_dir=self.base_dir,
            system_name=system_name, components=tuple(components),
            connections=tuple(connections), connectors=connectors,
            experiment=experiment, version=root.get("version"))

    def misplaced_annotations(self, annotations_el):
        for ann in _children(annotations_el):
            if ann.get("type") == DC_ANNOTATION:
                self.problem(ann, f"annotation '{ann.get('type')}' is read only inside "
                                  "ssd:DefaultExperiment/ssd:Annotations; move it there")

    def connectors(self, el, owner: str | None) -> tuple[Connector, ...]:
        result = []
        seen = set()
        for c_el in _children(el):
            name = c_el.get("name")
            who = f"component '{owner}'" if owner else "the system"
            if name in seen:
                self.problem(c_el, f"duplicate connector '{name}' on {who}", owner, name)
                continue
            seen.add(name)
            ctype, unit = "Real", None
            for t_el in _children(c_el):
                if etree.QName(t_el).namespace != SSC_NS:
                    continue
                local = etree.QName(t_el).localname
                if local == "Real":
                    unit = t_el.get("unit")
                elif local in ("Integer", "Boolean", "String"):
                    ctype = local
                elif local == "Enumeration":
                    ctype = "Integer"
                else:  # Binary
                    self.unsupported(t_el, f"{_label(t_el)} connector '{name}' on {who}")
                    ctype = None
                break
            if ctype is None:
                continue
            result.append(Connector(name, c_el.get("kind"), ctype, unit, c_el.get("description")))
        return tuple(result)

    def component(self, el) -> Component | None:
        name = el.get("name")
        ctype = el.get("type", FMU_MIME_TYPE)
        before = len(self.problems)
        if ctype != FMU_MIME_TYPE:
            self.problem(el, f"component '{name}': type '{ctype}' is not supported yet "
                             f"(only {FMU_MIME_TYPE})", component=name)
        implementation = el.get("implementation", "any")
        if implementation == "ModelExchange":
            self.problem(el, f"component '{name}': implementation 'ModelExchange' is not "
                             "supported yet (co-simulation only)", component=name)
        implementation = "CoSimulation"
        connectors: tuple[Connector, ...] = ()
        bindings = []
        for child in _children(el):
            local = etree.QName(child).localname
            if local == "Connectors":
                connectors = self.connectors(child, name)
            elif local == "ParameterBindings":
                for b_el in _children(child):
                    b = self.binding(b_el, name)
                    if b is not None:
                        bindings.append(b)
        if len(self.problems) > before:
            return None
        return Component(name, el.get("source"), ctype, connectors, tuple(bindings), implementation)

    def binding(self, el, component: str) -> ParameterBinding | None:
        before = len(self.problems)
        btype = el.get("type", PARAMETER_SET_MIME_TYPE)
        source = el.get("source")
        prefix = el.get("prefix", "")
        where = f"component '{component}': ssd:ParameterBinding"
        if btype != PARAMETER_SET_MIME_TYPE:
            self.problem(el, f"{where}: type '{btype}' is not supported yet "
                             f"(only {PARAMETER_SET_MIME_TYPE})", component)
        if el.get("sourceBase", "SSD") != "SSD":
            self.problem(el, f"{where}: sourceBase='{el.get('sourceBase')}' is not supported yet",
                         component)
        mapping = el.find(_ssd("ParameterMapping"))
        if mapping is not None:
            self.problem(mapping, f"{where}: ssd:ParameterMapping (.ssm) is not supported yet",
                         component)
        values_el = el.find(_ssd("ParameterValues"))
        if source is not None and values_el is not None:
            self.problem(el, f"{where}: has both a source and inline ssd:ParameterValues; "
                             "use one", component)
        if source is None and values_el is None:
            self.problem(el, f"{where}: has neither a source nor inline ssd:ParameterValues",
                         component)
        if len(self.problems) > before:
            return None
        if source is not None:
            ssv_path = _resolve_relative(self.base_dir, source)
            if ssv_path is None:
                self.problem(el, f"{where}: source '{source}' is not a relative file reference "
                                 "(URI schemes are not supported yet)", component)
                return None
            if not ssv_path.is_file():
                self.problem(el, f"{where}: parameter set file '{source}' not found "
                                 f"(looked for {ssv_path})", component)
                return None
            pset = _load_ssv(ssv_path, self.problems)
        else:
            sets = _children(values_el)
            if len(sets) != 1 or sets[0].tag != _ssv("ParameterSet"):
                self.problem(values_el, f"{where}: inline ssd:ParameterValues must hold exactly "
                                        "one ssv:ParameterSet", component)
                return None
            inline = copy.deepcopy(sets[0])  # keeps source lines
            schema_problems = _schema_problems(inline, _SSV_SCHEMA, self.where)
            if schema_problems:
                self.problems.extend(schema_problems)
                return None
            pset = _parameter_set_from(inline, self.where, None, self.problems)
        if pset is None:
            return None
        return ParameterBinding(source, prefix, pset)

    def connection(self, el) -> Connection | None:
        start_el, start_c = el.get("startElement"), el.get("startConnector")
        end_el, end_c = el.get("endElement"), el.get("endConnector")
        label = str(Connection(start_el, start_c, end_el, end_c))
        ok = True
        for element, connector in ((start_el, start_c), (end_el, end_c)):
            if element is None:
                if connector not in self.system_connectors:
                    self.problem(el, f"connection {label}: system '{self.system_name}' has no "
                                     f"connector '{connector}'", variable=connector)
                    ok = False
            elif element in self.failed:
                ok = False  # already reported
            elif element not in self.components:
                self.problem(el, f"connection {label}: no component '{element}' in system "
                                 f"'{self.system_name}'", component=element)
                ok = False
            elif connector not in {c.name for c in self.components[element].connectors}:
                self.problem(el, f"connection {label}: component '{element}' has no connector "
                                 f"'{connector}'", component=element, variable=connector)
                ok = False
        transformation = None
        for t_el in _children(el):
            if etree.QName(t_el).namespace != SSC_NS:
                continue
            local = etree.QName(t_el).localname
            if local == "LinearTransformation":
                transformation = LinearTransformation(_double(t_el.get("factor", "1.0")),
                                                      _double(t_el.get("offset", "0.0")))
            else:
                self.unsupported(t_el, f"connection {label}: {_label(t_el)}")
                ok = False
        return Connection(start_el, start_c, end_el, end_c, transformation) if ok else None

    # -- experiment ----------------------------------------------------------------------

    def experiment(self, el) -> Experiment | None:
        before = len(self.problems)
        start = _double(el.get("startTime", "0"))
        stop = el.get("stopTime")
        stop = _double(stop) if stop is not None else None
        if not math.isfinite(start):
            self.problem(el, f"startTime must be finite, not {el.get('startTime')}")
        if stop is not None and not (stop > start):
            self.problem(el, f"stopTime ({el.get('stopTime')}) must be greater than startTime "
                             f"({start:g})")
        step = None
        dc_el = None
        seen_types = set()
        annotations = el.find(_ssd("Annotations"))
        for ann in (_children(annotations) if annotations is not None else ()):
            atype = ann.get("type")
            if atype not in (OSP_ANNOTATION, DC_ANNOTATION):
                continue  # unknown annotations are ignored
            if atype in seen_types:
                self.problem(ann, f"duplicate annotation '{atype}' in ssd:DefaultExperiment")
                continue
            seen_types.add(atype)
            content = _children(ann)
            if atype == OSP_ANNOTATION:
                step = self.osp_step(ann, content)
            else:
                if len(content) != 1 or content[0].tag != _dc("Experiment"):
                    self.problem(ann, f"annotation '{DC_ANNOTATION}' must hold one dc:Experiment "
                                      f"element (xmlns:dc=\"{DC_NS}\")")
                else:
                    dc_el = content[0]
        algorithm, order, tracking = "gauss-seidel", None, ()
        if dc_el is not None:
            algorithm, order, tracking = self.dc_experiment(dc_el)
        if len(self.problems) > before:
            return None
        return Experiment(start, stop, step, algorithm, order, tracking)

    def osp_step(self, ann, content) -> float | None:
        step = None
        for algo in content:
            if algo.tag != _osp("Algorithm"):
                continue  # other OSP content is not ours to judge
            inner = _children(algo)
            if len(inner) != 1:
                self.problem(algo, "osp:Algorithm must hold exactly one algorithm element")
                continue
            fixed = inner[0]
            if fixed.tag != _osp("FixedStepAlgorithm"):
                self.unsupported(fixed, f"OSP algorithm {_label(fixed)}")
                continue
            text = fixed.get("baseStepSize")
            try:
                step = float(text)
            except (TypeError, ValueError):
                self.problem(fixed, f"osp:FixedStepAlgorithm: baseStepSize must be a number, "
                                    f"not {text!r}")
                continue
            if not (math.isfinite(step) and step > 0):
                self.problem(fixed, f"osp:FixedStepAlgorithm: baseStepSize must be > 0, not {text}")
                step = None
        return step

    def dc_experiment(self, el):
        known = {"algorithm", "order"}
        for attr in el.attrib:
            if attr not in known:
                self.problem(el, f"dc:Experiment: unknown attribute '{_short(attr)}'")
        algorithm = el.get("algorithm", "gauss-seidel")
        if algorithm not in ALGORITHMS:
            self.problem(el, f"dc:Experiment: algorithm must be one of {', '.join(ALGORITHMS)}, "
                             f"not '{algorithm}'")
            algorithm = "gauss-seidel"
        order = el.get("order")
        if order is not None:
            order = tuple(order.split())
            if not order:
                self.problem(el, "dc:Experiment: order is empty")
            seen = set()
            for n in order:
                if n in self.failed:
                    pass  # already reported
                elif n not in self.components:
                    self.problem(el, f"dc:Experiment: order names '{n}', which is not a "
                                     f"component of system '{self.system_name}'", component=n)
                elif n in seen:
                    self.problem(el, f"dc:Experiment: order names '{n}' twice", component=n)
                seen.add(n)
        tracking = []
        seen_names = set()
        t_known = {"name", "reference", "actual", "displayUnit", "factor"}
        for t_el in _children(el):
            if t_el.tag != _dc("TrackingError"):
                self.problem(t_el, f"dc:Experiment: unexpected element {_label(t_el)} "
                                   "(expected dc:TrackingError)")
                continue
            for attr in t_el.attrib:
                if attr not in t_known:
                    self.problem(t_el, f"dc:TrackingError: unknown attribute '{_short(attr)}'")
            missing = [a for a in ("name", "reference", "actual") if t_el.get(a) is None]
            if missing:
                self.problem(t_el, f"dc:TrackingError: missing attribute(s) {', '.join(missing)}")
                continue
            name = t_el.get("name")
            if name in seen_names:
                self.problem(t_el, f"dc:TrackingError: duplicate name '{name}'")
            seen_names.add(name)
            for attr in ("reference", "actual"):
                self.check_reference(t_el, name, attr, t_el.get(attr))
            factor_text = t_el.get("factor")
            factor = RAD_TO_DEG
            if factor_text is not None:
                try:
                    factor = float(factor_text)
                except ValueError:
                    self.problem(t_el, f"dc:TrackingError '{name}': factor must be a number, "
                                       f"not {factor_text!r}")
            tracking.append(TrackingError(name, t_el.get("reference"), t_el.get("actual"),
                                          t_el.get("displayUnit", "deg"), factor))
        return algorithm, order, tuple(tracking)

    def check_reference(self, el, name, attr, ref):
        """Check a ``component.variable`` reference (longest matching component name wins)."""
        if any(ref.startswith(c + ".") for c in self.failed):
            return  # already reported
        candidates = [c for c in self.components if ref.startswith(c + ".")]
        if not candidates:
            self.problem(el, f"dc:TrackingError '{name}': {attr} '{ref}' does not start with "
                             "the name of a component followed by '.'")
            return
        comp = max(candidates, key=len)
        var = ref[len(comp) + 1:]
        if var not in {c.name for c in self.components[comp].connectors}:
            self.problem(el, f"dc:TrackingError '{name}': {attr} '{ref}': component '{comp}' "
                             f"has no connector '{var}'", component=comp, variable=var)


def _load_ssd(path: Path) -> tuple[SystemStructure | None, list[_Problem]]:
    problems: list[_Problem] = []
    path = Path(path)
    if path.is_dir() or (path.is_file() and path.suffix.lower() == ".ssp"):
        problems.append(_Problem(str(path), None, "is an SSP archive or folder, not an .ssd "
                                                  "file; open it with open_ssp() first"))
        return None, problems
    root = _parse(path, problems)
    if root is None:
        return None, problems
    schema_problems = _schema_problems(root, _SSD_SCHEMA, str(path))
    if schema_problems:
        return None, schema_problems
    reader = _SsdReader(path, root)
    system = reader.read()
    return system, reader.problems


def read_ssd(path) -> SystemStructure:
    """Read, validate and check a system structure description (.ssd).

    The file is schema-validated before use, then checked: unique component names,
    connections to existing components/connectors, bound .ssv files present and
    schema-valid, tracking-error references and execution order naming existing
    components/connectors, ``stopTime > startTime`` and a positive step. Unsupported
    features (nested systems, signal dictionaries, parameter mappings, non-linear
    transformations, ...) are refused by name.

    Parameters
    ----------
    path : str or os.PathLike
        The .ssd file (for an .ssp archive, use :func:`open_ssp` first).

    Returns
    -------
    SystemStructure

    Raises
    ------
    SspError
        Listing every problem found (one per line, with file and line number). The
        ``problems`` attribute of the error holds them as a tuple of strings.
    """
    system, problems = _load_ssd(Path(path))
    if problems:
        raise _error(problems, path)
    return system


def validate(path) -> list[str]:
    """Return the schema and semantic problems of an .ssd or .ssv file.

    Parameters
    ----------
    path : str or os.PathLike
        An .ssd or .ssv file; the kind is chosen by the root element (by the suffix if
        the file cannot be parsed).

    Returns
    -------
    list of str
        ``"file:line: message"`` strings; empty if the file is fine.
    """
    path = Path(path)
    problems: list[_Problem] = []
    is_ssv = path.suffix.lower() == ".ssv"
    if path.is_file() and path.suffix.lower() not in (".ssp",):
        root = _parse(path, problems)
        if root is None:
            return [str(p) for p in _unique(problems)]
        is_ssv = root.tag == _ssv("ParameterSet")
    if is_ssv:
        _load_ssv(path, problems)
    else:
        _, problems = _load_ssd(path)
    return [str(p) for p in _unique(problems)]


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def _serialize(root) -> bytes:
    body = etree.tostring(root, pretty_print=True, xml_declaration=False, encoding="UTF-8")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + body


def _write_bytes(data: bytes, path: Path):
    path = Path(path)
    try:
        tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError as e:
        raise SspError(f"cannot write file: {e.strerror or e}", path=path) from e


def _check_written(root, schema: str, path):
    problems = _schema_problems(root, schema, str(path))
    if problems:
        raise _error([replace(p, message="would write an invalid file: " + p.message)
                      for p in problems], path)


def _add_units(root, after, tag):
    """Define, in a ``tag`` element (``ssd:Units``/``ssv:Units``) right after ``after``, every
    known unit ``root`` names.

    SSP 1.0: a ``unit`` attribute references a unit definition of the file. Units not in
    :data:`components.units.SI_UNITS` are left undefined (readers here do not require them).
    """
    from components.units import SI_UNITS

    names = []
    for el in root.iter():
        unit = el.get("unit") if isinstance(el.tag, str) else None
        if unit and unit not in names and unit in SI_UNITS:
            names.append(unit)
    if not names:
        return
    units = etree.Element(tag)
    for name in names:
        u = etree.SubElement(units, _ssc("Unit"), name=name)
        base = etree.SubElement(u, _ssc("BaseUnit"))
        for k, v in SI_UNITS[name].items():
            base.set(k, str(v))
    after.addnext(units)


def _ssv_element(pset: ParameterSet, nsmap=None):
    root = etree.Element(_ssv("ParameterSet"), nsmap=nsmap)
    root.set("version", "1.0")
    root.set("name", pset.name)
    params = etree.SubElement(root, _ssv("Parameters"))
    for p in pset.parameters:
        p_el = etree.SubElement(params, _ssv("Parameter"), name=p.name)
        v_el = etree.SubElement(p_el, _ssv(p.type))
        if p.type == "Real":
            v_el.set("value", _fmt_double(p.value))
            if p.unit is not None:
                v_el.set("unit", p.unit)
        elif p.type == "Integer":
            v_el.set("value", str(int(p.value)))
        elif p.type == "Boolean":
            v_el.set("value", "true" if p.value else "false")
        else:
            v_el.set("value", p.value)
    _add_units(root, params, _ssv("Units"))
    return root


def write_ssv(parameter_set: ParameterSet, path) -> None:
    """Write a parameter set as a schema-valid, pretty-printed .ssv file.

    Parameters
    ----------
    parameter_set : ParameterSet
    path : str or os.PathLike
        Destination file (its folder must exist).

    Raises
    ------
    SspError
        If the result would not be schema-valid or the file cannot be written.
    """
    root = _ssv_element(parameter_set, nsmap=_SSV_NSMAP)
    _check_written(root, _SSV_SCHEMA, path)
    _write_bytes(_serialize(root), Path(path))


def _connectors_element(parent, connectors):
    if not connectors:
        return
    cs = etree.SubElement(parent, _ssd("Connectors"))
    for c in connectors:
        c_el = etree.SubElement(cs, _ssd("Connector"), name=c.name, kind=c.kind)
        if c.description is not None:
            c_el.set("description", c.description)
        t_el = etree.SubElement(c_el, _ssc(c.type))
        if c.type == "Real" and c.unit is not None:
            t_el.set("unit", c.unit)


def _ssd_element(system: SystemStructure):
    root = etree.Element(_ssd("SystemStructureDescription"), nsmap=_SSD_NSMAP)
    root.set("version", system.version or "1.0")
    root.set("name", system.name)
    sys_el = etree.SubElement(root, _ssd("System"), name=system.system_name)
    _connectors_element(sys_el, system.connectors)
    if system.components:
        elements = etree.SubElement(sys_el, _ssd("Elements"))
        for comp in system.components:
            c_el = etree.SubElement(elements, _ssd("Component"), name=comp.name)
            if comp.type != FMU_MIME_TYPE:
                c_el.set("type", comp.type)
            c_el.set("source", comp.source)
            c_el.set("implementation", comp.implementation)
            _connectors_element(c_el, comp.connectors)
            if comp.bindings:
                bs = etree.SubElement(c_el, _ssd("ParameterBindings"))
                for b in comp.bindings:
                    b_el = etree.SubElement(bs, _ssd("ParameterBinding"))
                    if b.source is not None:
                        b_el.set("source", b.source)
                    if b.prefix:
                        b_el.set("prefix", b.prefix)
                    if b.source is None:
                        values = etree.SubElement(b_el, _ssd("ParameterValues"))
                        values.append(_ssv_element(b.parameter_set))
    if system.connections:
        conns = etree.SubElement(sys_el, _ssd("Connections"))
        for c in system.connections:
            c_el = etree.SubElement(conns, _ssd("Connection"))
            if c.start_element is not None:
                c_el.set("startElement", c.start_element)
            c_el.set("startConnector", c.start_connector)
            if c.end_element is not None:
                c_el.set("endElement", c.end_element)
            c_el.set("endConnector", c.end_connector)
            if c.transformation is not None:
                etree.SubElement(c_el, _ssc("LinearTransformation"),
                                 factor=_fmt_double(c.transformation.factor),
                                 offset=_fmt_double(c.transformation.offset))
    exp = system.experiment
    e_el = etree.SubElement(root, _ssd("DefaultExperiment"),
                            startTime=_fmt_double(exp.start_time))
    if exp.stop_time is not None:
        e_el.set("stopTime", _fmt_double(exp.stop_time))
    write_dc = exp.algorithm != "gauss-seidel" or exp.order is not None or exp.tracking
    if exp.step_size is not None or write_dc:
        anns = etree.SubElement(e_el, _ssd("Annotations"))
        if exp.step_size is not None:
            ann = etree.SubElement(anns, _ssc("Annotation"), type=OSP_ANNOTATION)
            algo = etree.SubElement(ann, _osp("Algorithm"))
            etree.SubElement(algo, _osp("FixedStepAlgorithm"),
                             baseStepSize=_fmt_double(exp.step_size))
        if write_dc:
            ann = etree.SubElement(anns, _ssc("Annotation"), type=DC_ANNOTATION)
            dc_el = etree.SubElement(ann, _dc("Experiment"), algorithm=exp.algorithm)
            if exp.order is not None:
                bad = [n for n in exp.order if not n or any(ch.isspace() for ch in n)]
                if bad:
                    raise SspError(f"component name {bad[0]!r} cannot appear in the execution "
                                   "order (names in dc:Experiment/@order must not contain "
                                   "spaces)", component=bad[0])
                dc_el.set("order", " ".join(exp.order))
            for t in exp.tracking:
                etree.SubElement(dc_el, _dc("TrackingError"), name=t.name,
                                 reference=t.reference, actual=t.actual,
                                 displayUnit=t.display_unit, factor=_fmt_double(t.factor))
    _add_units(root, sys_el, _ssd("Units"))
    return root


def write_ssd(system: SystemStructure, path) -> None:
    """Write a system structure as a schema-valid, pretty-printed .ssd file.

    Bindings with a `source` are written as references (the .ssv files themselves are not
    written; use :func:`write_ssv`); bindings without one are written inline. The step size
    goes into the OSP annotation, algorithm/order/tracking errors into the
    ``org.deltacosim.experiment`` annotation (only if not the defaults); the ``osp`` and
    ``dc`` namespaces are declared on the root element.

    Parameters
    ----------
    system : SystemStructure
    path : str or os.PathLike
        Destination file (its folder must exist).

    Raises
    ------
    SspError
        If the result would not be schema-valid or the file cannot be written.
    """
    root = _ssd_element(system)
    _check_written(root, _SSD_SCHEMA, path)
    for ps in root.iter(_ssv("ParameterSet")):  # lax content: not checked by the SSD schema
        _check_written(copy.deepcopy(ps), _SSV_SCHEMA, path)
    _write_bytes(_serialize(root), Path(path))


# --------------------------------------------------------------------------------------------
# Archives
# --------------------------------------------------------------------------------------------


def _member_parts(info: zipfile.ZipInfo, archive: Path) -> list[str]:
    """Check one archive member for safety; return its path components."""
    name = info.filename
    norm = name.replace("\\", "/")

    def refuse(why):
        raise SspError(f"unsafe archive member '{name}': {why}; refused", path=archive)

    if norm.startswith("/") or re.match(r"^[A-Za-z]:", norm):
        refuse("absolute path")
    parts = [p for p in norm.split("/") if p not in ("", ".")]
    if ".." in parts:
        refuse("'..' path component")
    if not parts:
        refuse("empty path")
    if "\x00" in norm:
        refuse("NUL character in name")
    mode = info.external_attr >> 16
    if stat.S_ISLNK(mode):
        refuse("symbolic link")
    if info.flag_bits & 0x1:
        refuse("encrypted member")
    return parts


def _extract(archive: Path, dest: Path) -> None:
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as e:
        raise SspError(f"not a valid SSP (zip) archive: {e}", path=archive) from e
    with zf:
        infos = zf.infolist()
        plan = []
        total = 0
        for info in infos:
            parts = _member_parts(info, archive)
            total += info.file_size
            if total > MAX_UNCOMPRESSED_SIZE:
                raise SspError(f"archive member '{info.filename}': total uncompressed size "
                               f"exceeds the limit of {MAX_UNCOMPRESSED_SIZE} bytes; refused",
                               path=archive)
            plan.append((info, parts))
        if not any(parts == [SSD_FILE_NAME] and not info.is_dir() for info, parts in plan):
            nested = [info.filename for info, parts in plan if parts[-1] == SSD_FILE_NAME]
            hint = f" (found '{nested[0]}'; it must be at the archive root)" if nested else ""
            raise SspError(f"archive holds no {SSD_FILE_NAME}{hint}", path=archive)
        dest_resolved = dest.resolve()
        written = 0
        for info, parts in plan:
            target = dest.joinpath(*parts)
            if not target.resolve().is_relative_to(dest_resolved):  # defence in depth
                raise SspError(f"unsafe archive member '{info.filename}': leaves the extraction "
                               "folder; refused", path=archive)
            try:
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(info) as src, open(target, "xb") as dst:
                    size = 0
                    while chunk := src.read(1 << 20):
                        size += len(chunk)
                        written += len(chunk)
                        if size > info.file_size or written > MAX_UNCOMPRESSED_SIZE:
                            raise SspError(f"archive member '{info.filename}': more data than "
                                           "declared or total size over the limit; refused",
                                           path=archive)
                        dst.write(chunk)
            except FileExistsError as e:
                raise SspError(f"archive member '{info.filename}': duplicate member name",
                               path=archive) from e
            except (zipfile.BadZipFile, OSError, NotImplementedError, RuntimeError) as e:
                raise SspError(f"archive member '{info.filename}': cannot extract: {e}",
                               path=archive) from e


@contextlib.contextmanager
def open_ssp(path) -> Iterator[Path]:
    """Give the path of the ``SystemStructure.ssd`` of an SSP, extracting archives.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.ssp`` (zip) archive, a folder holding ``SystemStructure.ssd``, or an .ssd file.

    Yields
    ------
    pathlib.Path
        For an archive, ``SystemStructure.ssd`` in a temporary folder holding the extracted
        archive, deleted when the context exits; otherwise the .ssd in place.

    Raises
    ------
    SspError
        If the path does not exist, the folder or archive holds no ``SystemStructure.ssd``,
        or an archive member is unsafe (absolute path, ``..``, symbolic link, encrypted) or
        the archive is larger than :data:`MAX_UNCOMPRESSED_SIZE` uncompressed.

    Examples
    --------
    >>> with open_ssp("system.ssp") as ssd:          # doctest: +SKIP
    ...     system = read_ssd(ssd)
    """
    path = Path(path)
    if path.is_dir():
        ssd = path / SSD_FILE_NAME
        if not ssd.is_file():
            raise SspError(f"folder holds no {SSD_FILE_NAME}", path=path)
        yield ssd
        return
    if not path.is_file():
        raise SspError("file not found", path=path)
    if path.suffix.lower() == ".ssd":
        yield path
        return
    if path.suffix.lower() == ".ssp" or zipfile.is_zipfile(path):
        with tempfile.TemporaryDirectory(prefix="deltacosim-ssp-") as tmp:
            _extract(path, Path(tmp))
            yield Path(tmp) / SSD_FILE_NAME
        return
    yield path


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


class _Resources:
    """Files to store under ``resources/``: identical content stored once, names unique."""

    def __init__(self):
        self.by_digest: dict[str, str] = {}
        self.files: dict[str, Path] = {}
        self.taken: set[str] = set()  # case-folded, for case-insensitive file systems

    def add(self, file: Path, name: str) -> str:
        """Add `file` as ``resources/<name>``; return the URI to write as ``source``."""
        digest = _sha256(file)
        if digest not in self.by_digest:
            stem, suffix = os.path.splitext(name)
            arcname, n = f"resources/{name}", 1
            while arcname.casefold() in self.taken:
                n += 1
                arcname = f"resources/{stem}_{n}{suffix}"
            self.by_digest[digest] = arcname
            self.files[arcname] = file
            self.taken.add(arcname.casefold())
        return quote(self.by_digest[digest])  # a URI: "my model.fmu" -> "my%20model.fmu"


def pack_ssp(ssd_path, out_path, fmu_paths: Mapping[str, os.PathLike | str]) -> None:
    """Write a self-contained .ssp archive of a system structure.

    The archive holds ``SystemStructure.ssd`` (the original .ssd with every component source
    rewritten to ``resources/<fmu file name>`` and every parameter binding source to
    ``resources/<name>.ssv``, the ``osp`` and ``dc`` namespaces moved to the root element), the
    bound .ssv files and the FMUs under ``resources/``. Files with identical content are stored
    once; different files with the same name get a numbered suffix. The FMUs are copied, not
    opened.

    Parameters
    ----------
    ssd_path : str or os.PathLike
        The .ssd (or anything :func:`open_ssp` accepts).
    out_path : str or os.PathLike
        The .ssp file to write (replaced atomically).
    fmu_paths : mapping of str to path
        Component ``source`` as written in the .ssd -> the .fmu file on disk. A source not
        in the mapping is resolved relative to the .ssd's folder.

    Raises
    ------
    SspError
        If the .ssd is invalid, an FMU cannot be found, or the archive cannot be written.
    """
    out_path = Path(out_path)
    fmu_paths = {str(k): Path(v) for k, v in fmu_paths.items()}
    with open_ssp(ssd_path) as ssd:
        system = read_ssd(ssd)
        problems: list[_Problem] = []
        root = _parse(ssd, problems)  # already validated by read_ssd
        if root is None:
            raise _error(problems, ssd)
        resources = _Resources()
        comp_els = [el for el in _children(root.find(_ssd("System")).find(_ssd("Elements")))
                    if el.tag == _ssd("Component")] if system.components else []
        for comp_el, comp in zip(comp_els, system.components):
            fmu = fmu_paths.get(comp.source)
            if fmu is None:
                fmu = _resolve_relative(system.base_dir, comp.source)
            if fmu is None or not fmu.is_file():
                raise SspError(f"FMU for source '{comp.source}' not found"
                               + (f" (looked for {fmu})" if fmu is not None else "")
                               + "; pass it in fmu_paths", path=ssd, component=comp.name)
            comp_el.set("source", resources.add(fmu, fmu.name))
            b_els = comp_el.find(_ssd("ParameterBindings"))
            for b_el, binding in zip(_children(b_els) if b_els is not None else (), comp.bindings):
                if binding.source is None:
                    continue
                ssv = binding.parameter_set.path
                b_el.set("source", resources.add(ssv, Path(ssv).stem + ".ssv"))
        top = {p: ns for p, ns in (("osp", OSP_NS), ("dc", DC_NS))
               if root.nsmap.get(p) in (None, ns)}
        etree.cleanup_namespaces(root, top_nsmap=top)
        data = _serialize(root)
        tmp = out_path.with_name(f".{out_path.name}.tmp{os.getpid()}")
        try:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
                zf.writestr(SSD_FILE_NAME, data)
                for arcname, file in resources.files.items():
                    method = zipfile.ZIP_STORED if arcname.endswith(".fmu") else zipfile.ZIP_DEFLATED
                    zf.write(file, arcname, compress_type=method)
            os.replace(tmp, out_path)
        except OSError as e:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise SspError(f"cannot write archive: {e.strerror or e}", path=out_path) from e
