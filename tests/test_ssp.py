"""Tests of the SSP 1.0 file layer (orchestrator.ssp)."""

import math
import re
import stat
import zipfile
from pathlib import Path

import fmpy
import pytest
from lxml import etree

from orchestrator import ssp
from orchestrator.errors import SspError
from orchestrator.ssp import (
    Component, Connection, Connector, Experiment, LinearTransformation, ParameterBinding,
    ParameterSet, ParameterValue, SystemStructure, TrackingError,
)

DATA = Path(__file__).parent / "data" / "ssp"
EXAMPLE = DATA / "example" / "SystemStructure.ssd"
SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"

HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="t"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"
    xmlns:dc="urn:deltacosim:ssp:1">
"""
TAIL = "</ssd:SystemStructureDescription>\n"

TWO_COMPONENTS = """
  <ssd:System name="s">
    <ssd:Elements>
      <ssd:Component name="a" source="a.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        {a_extra}
      </ssd:Component>
      <ssd:Component name="b" source="b.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="{start}" endElement="b" endConnector="u">{transformation}</ssd:Connection>
    </ssd:Connections>
  </ssd:System>
"""


def ssd_text(body=None, *, a_extra="", start="y", transformation="", experiment=""):
    if body is None:
        body = TWO_COMPONENTS.format(a_extra=a_extra, start=start, transformation=transformation)
    return HEAD + body + experiment + TAIL


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def schema(name):
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / name)))


def assert_schema_valid(path, xsd):
    s = schema(xsd)
    doc = etree.parse(str(path))
    assert s.validate(doc), [e.message for e in s.error_log]


def sample_system(base_dir) -> SystemStructure:
    gains = ParameterSet("gains", (
        ParameterValue("Kp", "Real", 120.0),
        ParameterValue("Kd", "Real", 4.5, unit="V.s/rad"),
        ParameterValue("enabled", "Boolean", False),
    ))
    motor_params = ssp.read_ssv(DATA / "example" / "motor.ssv")
    return SystemStructure(
        name="demo", path=None, base_dir=base_dir, system_name="joint1",
        components=(
            Component("trajectory", "resources/trajectory.fmu", connectors=(
                Connector("q_d_1", "output", "Real", unit="rad", description="reference"),
                Connector("n", "parameter", "Integer"),
                Connector("label", "parameter", "String"),
            )),
            Component("controller", "resources/pd.fmu", connectors=(
                Connector("q_ref", "input", unit="rad"),
                Connector("q_meas", "input", unit="rad"),
                Connector("u", "output", unit="V"),
                Connector("enabled", "parameter", "Boolean"),
            ), bindings=(ParameterBinding(None, "", gains),)),
            Component("motor1", "resources/dc_motor.fmu", connectors=(
                Connector("u", "input", unit="V"),
                Connector("q", "output", unit="rad"),
            ), bindings=(ParameterBinding("motor.ssv", "", motor_params),)),
            Component("motor2", "resources/dc_motor.fmu", connectors=(
                Connector("u", "input", unit="V"),
                Connector("q", "output", unit="rad"),
            ), bindings=(ParameterBinding("motor.ssv", "m.", motor_params),)),
        ),
        connections=(
            Connection("trajectory", "q_d_1", "controller", "q_ref"),
            Connection("controller", "u", "motor1", "u", LinearTransformation(0.5, -0.25)),
            Connection("controller", "u", "motor2", "u"),
            Connection("motor1", "q", "controller", "q_meas"),
            Connection("motor1", "q", None, "q_out"),
        ),
        connectors=(Connector("q_out", "output", unit="rad"),),
        experiment=Experiment(
            start_time=0.5, stop_time=10.0, step_size=1e-3, algorithm="jacobi",
            order=("trajectory", "controller", "motor1", "motor2"),
            tracking=(TrackingError("joint 1", "trajectory.q_d_1", "motor1.q"),
                      TrackingError("joint 1 rad", "trajectory.q_d_1", "motor1.q", "rad", 1.0)),
        ),
    )


def copy_example(tmp_path) -> Path:
    folder = tmp_path / "example"
    folder.mkdir()
    for f in (DATA / "example").iterdir():
        (folder / f.name).write_bytes(f.read_bytes())
    return folder / "SystemStructure.ssd"


# --------------------------------------------------------------------------------------------
# Reading the hand-written example
# --------------------------------------------------------------------------------------------


def test_example_reads_with_annotations():
    system = ssp.read_ssd(EXAMPLE)
    assert ssp.validate(EXAMPLE) == []
    assert system.name == "joint1-demo" and system.system_name == "joint1"
    assert system.base_dir == EXAMPLE.parent
    assert [c.name for c in system.components] == ["trajectory", "controller", "motor1"]
    exp = system.experiment
    assert (exp.start_time, exp.stop_time, exp.step_size) == (0.0, 10.0, 0.001)
    assert exp.algorithm == "jacobi"
    assert exp.order == ("trajectory", "controller", "motor1")
    assert exp.tracking[0] == TrackingError("joint 1", "trajectory.q_d_1", "motor1.q", "deg",
                                            57.29577951308232)
    assert exp.tracking[1].display_unit == "rad" and exp.tracking[1].factor == 1.0
    # Enumeration connectors are Integer
    assert system.connector("trajectory", "mode").type == "Integer"
    assert system.connector(None, "q_out") == Connector("q_out", "output", "Real", "rad")
    assert system.connections[1].transformation == LinearTransformation(0.5, 0.1)
    assert system.connections[3].end_element is None
    ctrl = system.component("controller")
    assert ctrl.bindings[0].source is None
    assert ctrl.bindings[0].parameter_set.as_dict() == {"Kp": 120.0, "Kd": 4.5, "enabled": True}
    motor = system.component("motor1")
    assert motor.bindings[0].prefix == "motor."
    assert motor.bindings[0].as_dict() == {"motor.R": 0.299, "motor.L": 8.2e-5}
    assert motor.bindings[0].parameter_set.path == EXAMPLE.parent / "motor.ssv"
    assert system.source_path("motor1") == EXAMPLE.parent / "resources" / "dc_motor.fmu"


def test_parsed_objects_are_immutable():
    system = ssp.read_ssd(EXAMPLE)
    with pytest.raises(AttributeError):
        system.name = "x"
    assert isinstance(system.components, tuple)
    assert isinstance(system.components[0].connectors, tuple)
    assert isinstance(system.components[0].bindings[0].parameter_set.parameters, tuple)
    hash(system.experiment)


def test_defaults_without_default_experiment(tmp_path):
    system = ssp.read_ssd(write(tmp_path / "s.ssd", ssd_text()))
    assert system.experiment == Experiment()
    assert system.components[0].implementation == "CoSimulation"
    assert system.components[0].type == "application/x-fmu-sharedlibrary"


def test_component_lookup_errors():
    system = ssp.read_ssd(EXAMPLE)
    with pytest.raises(SspError, match="no component named 'nope'"):
        system.component("nope")
    with pytest.raises(SspError, match="'motor1.nope'"):
        system.connector("motor1", "nope")


# --------------------------------------------------------------------------------------------
# Round trips
# --------------------------------------------------------------------------------------------


def test_ssd_round_trip(tmp_path):
    system = sample_system(tmp_path)
    ssp.write_ssv(system.component("motor1").bindings[0].parameter_set, tmp_path / "motor.ssv")
    out = tmp_path / "SystemStructure.ssd"
    ssp.write_ssd(system, out)
    assert_schema_valid(out, "SystemStructureDescription.xsd")
    assert ssp.validate(out) == []
    back = ssp.read_ssd(out)
    assert back.path == out and back.base_dir == tmp_path
    for attr in ("name", "system_name", "components", "connections", "connectors", "experiment",
                 "version"):
        assert getattr(back, attr) == getattr(system, attr), attr
    assert back == replace_paths(system, out)
    # writing what was read gives the same file
    again = tmp_path / "again.ssd"
    ssp.write_ssd(back, again)
    assert again.read_bytes() == out.read_bytes()


def replace_paths(system, path):
    from dataclasses import replace
    return replace(system, path=path, base_dir=path.parent)


def test_ssd_round_trip_of_example(tmp_path):
    system = ssp.read_ssd(copy_example(tmp_path))
    out = tmp_path / "example" / "rewritten.ssd"
    ssp.write_ssd(system, out)
    assert_schema_valid(out, "SystemStructureDescription.xsd")
    back = ssp.read_ssd(out)
    assert back.components == system.components
    assert back.connections == system.connections
    assert back.experiment == system.experiment


def test_ssv_round_trip(tmp_path):
    pset = ParameterSet("all types", (
        ParameterValue("r", "Real", 0.1, unit="m"),
        ParameterValue("tiny", "Real", 1e-300),
        ParameterValue("big", "Real", -math.inf),
        ParameterValue("i", "Integer", -42),
        ParameterValue("b", "Boolean", True),
        ParameterValue("s", "String", "a <b> & \"c\" é"),
    ))
    out = tmp_path / "p.ssv"
    ssp.write_ssv(pset, out)
    assert_schema_valid(out, "SystemStructureParameterValues.xsd")
    assert ssp.validate(out) == []
    back = ssp.read_ssv(out)
    assert back == pset
    assert back.path == out
    assert back.as_dict()["i"] == -42 and type(back.as_dict()["i"]) is int
    assert back.as_dict()["b"] is True


def test_parameter_value_types_are_checked():
    assert ParameterValue("x", "Real", 3).value == 3.0
    with pytest.raises(ValueError):
        ParameterValue("x", "Integer", 1.5)
    with pytest.raises(ValueError):
        ParameterValue("x", "Boolean", 1)
    with pytest.raises(ValueError):
        Connector("x", "sideways")


def test_written_files_declare_namespaces_on_root(tmp_path):
    system = sample_system(tmp_path)
    out = tmp_path / "s.ssd"
    ssp.write_ssd(system, out)
    text = out.read_text(encoding="utf-8")
    root_tag = re.search(r"<ssd:SystemStructureDescription\b[^>]*>", text).group(0)
    assert 'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"' in root_tag
    assert 'xmlns:dc="urn:deltacosim:ssp:1"' in root_tag
    assert text.count("xmlns:osp=") == 1 and text.count("xmlns:dc=") == 1
    assert "<osp:Algorithm>" in text  # no declaration on osp:Algorithm (libcosim)
    assert '<osp:FixedStepAlgorithm baseStepSize="0.001"/>' in text
    assert text.startswith("<?xml")
    assert "\n    <ssd:Elements>" in text  # pretty-printed


def test_writer_refuses_invalid_output(tmp_path):
    system = SystemStructure("n", None, tmp_path, "s", components=(Component("", "a.fmu"),))
    with pytest.raises(SspError, match="would write an invalid file"):
        ssp.write_ssd(system, tmp_path / "bad.ssd")
    assert not (tmp_path / "bad.ssd").exists()


# --------------------------------------------------------------------------------------------
# Schema and semantic errors
# --------------------------------------------------------------------------------------------


def test_schema_invalid_names_file_and_lines(tmp_path):
    text = ssd_text().replace('kind="output"', 'kind="sideways"').replace(
        "<ssd:Connections>", "<ssd:Bogus/>\n    <ssd:Connections>")
    path = write(tmp_path / "broken.ssd", text)
    with pytest.raises(SspError, match=r"broken\.ssd") as info:
        ssp.read_ssd(path)
    msg = str(info.value)
    lines = text.splitlines()
    kind_line = next(i for i, l in enumerate(lines, 1) if "sideways" in l)
    bogus_line = next(i for i, l in enumerate(lines, 1) if "Bogus" in l)
    assert f"broken.ssd:{kind_line}: schema:" in msg and "sideways" in msg
    assert f"broken.ssd:{bogus_line}: schema:" in msg and "ssd:Bogus" in msg
    assert "2 problems" in msg
    assert len(info.value.problems) == 2
    assert ssp.validate(path) == list(info.value.problems)


def test_single_schema_error_names_line(tmp_path):
    path = write(tmp_path / "one.ssd", ssd_text().replace(' name="t"', ""))
    with pytest.raises(SspError, match=r"one\.ssd: line \d+: schema: .*'name' is required"):
        ssp.read_ssd(path)


def test_not_well_formed(tmp_path):
    path = write(tmp_path / "nwf.ssd", ssd_text().replace("</ssd:System>", ""))
    with pytest.raises(SspError, match=r"nwf\.ssd: line \d+: not well-formed XML"):
        ssp.read_ssd(path)


def test_missing_file(tmp_path):
    with pytest.raises(SspError, match=r"nothere\.ssd: file not found"):
        ssp.read_ssd(tmp_path / "nothere.ssd")


def test_connection_to_missing_connector(tmp_path):
    path = write(tmp_path / "c.ssd", ssd_text(start="nonexistent"))
    with pytest.raises(SspError, match=r"component 'a' has no connector 'nonexistent'") as info:
        ssp.read_ssd(path)
    assert info.value.component == "a" and info.value.variable == "nonexistent"
    assert "c.ssd" in str(info.value)


def test_connection_to_missing_component_and_system_connector(tmp_path):
    text = ssd_text().replace('endElement="b"', 'endElement="ghost"')
    text = text.replace("</ssd:Connections>", '<ssd:Connection startElement="a" startConnector="y"'
                        ' endConnector="sysout"/></ssd:Connections>')
    problems = ssp.validate(write(tmp_path / "c.ssd", text))
    assert any("no component 'ghost'" in p for p in problems)
    assert any("has no connector 'sysout'" in p for p in problems)


def test_duplicate_component_names(tmp_path):
    text = ssd_text().replace('name="b" source', 'name="a" source')
    with pytest.raises(SspError, match="duplicate component name 'a'"):
        ssp.read_ssd(write(tmp_path / "d.ssd", text))


def test_missing_ssv(tmp_path):
    extra = ('<ssd:ParameterBindings><ssd:ParameterBinding source="params/missing.ssv"/>'
             '</ssd:ParameterBindings>')
    path = write(tmp_path / "m.ssd", ssd_text(a_extra=extra))
    with pytest.raises(SspError, match=r"m\.ssd.*parameter set file 'params/missing\.ssv' not found"):
        ssp.read_ssd(path)


def test_invalid_ssv_is_reported_with_its_own_name(tmp_path):
    write(tmp_path / "bad.ssv", '<?xml version="1.0"?>\n<ssv:ParameterSet version="1.0" name="p" '
          'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">\n'
          '<ssv:Parameters>\n<ssv:Parameter name="x"><ssv:Real value="abc"/></ssv:Parameter>\n'
          '</ssv:Parameters></ssv:ParameterSet>\n')
    extra = '<ssd:ParameterBindings><ssd:ParameterBinding source="bad.ssv"/></ssd:ParameterBindings>'
    path = write(tmp_path / "s.ssd", ssd_text(a_extra=extra))
    with pytest.raises(SspError, match=r"bad\.ssv.*line 4.*schema:.*abc"):
        ssp.read_ssd(path)
    with pytest.raises(SspError, match=r"bad\.ssv: line 4: schema:"):
        ssp.read_ssv(tmp_path / "bad.ssv")


def test_inline_parameter_set_is_schema_checked(tmp_path):
    extra = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>\n'
             '<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>\n'
             '<ssv:Parameter name="x"><ssv:Integer value="1.5"/></ssv:Parameter>\n'
             '</ssv:Parameters></ssv:ParameterSet>'
             '</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')
    text = ssd_text(a_extra=extra)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if 'value="1.5"' in l)
    with pytest.raises(SspError, match=rf"s\.ssd: line {line}: schema:.*1\.5"):
        ssp.read_ssd(write(tmp_path / "s.ssd", text))


def test_binding_with_both_and_neither_source(tmp_path):
    write(tmp_path / "p.ssv", '<ssv:ParameterSet version="1.0" name="p" '
          'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">'
          '<ssv:Parameters/></ssv:ParameterSet>')
    both = ('<ssd:ParameterBindings><ssd:ParameterBinding source="p.ssv"><ssd:ParameterValues>'
            '<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters/></ssv:ParameterSet>'
            '</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')
    with pytest.raises(SspError, match="both a source and inline"):
        ssp.read_ssd(write(tmp_path / "b.ssd", ssd_text(a_extra=both)))
    neither = '<ssd:ParameterBindings><ssd:ParameterBinding/></ssd:ParameterBindings>'
    with pytest.raises(SspError, match="neither a source nor inline"):
        ssp.read_ssd(write(tmp_path / "n.ssd", ssd_text(a_extra=neither)))


EXPERIMENT = """
  <ssd:DefaultExperiment startTime="{start}" stopTime="{stop}">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step}"/></osp:Algorithm>
      </ssc:Annotation>
      <ssc:Annotation type="org.deltacosim.experiment">
        <dc:Experiment algorithm="{algorithm}" order="{order}">
          <dc:TrackingError name="e" reference="{ref}" actual="b.u"/>
        </dc:Experiment>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
"""


def experiment(**kw):
    values = dict(start="0", stop="1", step="0.01", algorithm="gauss-seidel", order="a b", ref="a.y")
    values.update(kw)
    return EXPERIMENT.format(**values)


def test_experiment_annotations_read(tmp_path):
    system = ssp.read_ssd(write(tmp_path / "e.ssd", ssd_text(experiment=experiment())))
    assert system.experiment == Experiment(0.0, 1.0, 0.01, "gauss-seidel", ("a", "b"),
                                           (TrackingError("e", "a.y", "b.u"),))


@pytest.mark.parametrize("kw, pattern", [
    (dict(stop="0"), r"stopTime \(0\) must be greater than startTime"),
    (dict(step="0"), r"baseStepSize must be > 0"),
    (dict(step="-1e-3"), r"baseStepSize must be > 0"),
    (dict(step="fast"), r"baseStepSize must be a number"),
    (dict(algorithm="newton"), r"algorithm must be one of gauss-seidel, jacobi"),
    (dict(order="a c"), r"order names 'c', which is not a component"),
    (dict(order="a a b"), r"order names 'a' twice"),
    (dict(ref="c.y"), r"reference 'c.y' does not start with the name of a component"),
    (dict(ref="a.nope"), r"reference 'a.nope': component 'a' has no connector 'nope'"),
])
def test_experiment_semantic_errors(tmp_path, kw, pattern):
    path = write(tmp_path / "e.ssd", ssd_text(experiment=experiment(**kw)))
    with pytest.raises(SspError, match=pattern):
        ssp.read_ssd(path)


def test_dc_annotation_typos_are_reported(tmp_path):
    exp = experiment().replace('actual="b.u"', 'actual="b.u" facter="2"')
    with pytest.raises(SspError, match="unknown attribute 'facter'"):
        ssp.read_ssd(write(tmp_path / "e.ssd", ssd_text(experiment=exp)))


@pytest.mark.parametrize("replace_from, replace_to, pattern", [
    ("</ssd:Elements>",
     '<ssd:System name="inner"/></ssd:Elements>',
     r"nested ssd:System 'inner' is not supported yet"),
    ("</ssd:Elements>",
     '<ssd:SignalDictionaryReference name="sd" dictionary="d"/></ssd:Elements>',
     r"ssd:SignalDictionaryReference 'sd' is not supported yet"),
    ("{transformation}",
     "<ssc:BooleanMappingTransformation><ssc:MapEntry source=\"true\" target=\"false\"/>"
     "</ssc:BooleanMappingTransformation>",
     r"ssc:BooleanMappingTransformation is not supported yet"),
    ("{transformation}",
     "<ssc:IntegerMappingTransformation><ssc:MapEntry source=\"1\" target=\"2\"/>"
     "</ssc:IntegerMappingTransformation>",
     r"ssc:IntegerMappingTransformation is not supported yet"),
    ("{transformation}",
     "<ssc:EnumerationMappingTransformation><ssc:MapEntry source=\"a\" target=\"b\"/>"
     "</ssc:EnumerationMappingTransformation>",
     r"ssc:EnumerationMappingTransformation is not supported yet"),
    ("{a_extra}",
     '<ssd:ParameterBindings><ssd:ParameterBinding source="p.ssv">'
     '<ssd:ParameterMapping source="m.ssm"/></ssd:ParameterBinding></ssd:ParameterBindings>',
     r"ssd:ParameterMapping \(\.ssm\) is not supported yet"),
    ('source="b.fmu"', 'source="b.fmu" implementation="ModelExchange"',
     r"implementation 'ModelExchange' is not supported yet"),
    ('source="b.fmu"', 'source="b.ssp" type="application/x-ssp-package"',
     r"type 'application/x-ssp-package' is not supported yet"),
])
def test_unsupported_features_are_refused(tmp_path, replace_from, replace_to, pattern):
    template = HEAD + TWO_COMPONENTS.replace(replace_from, replace_to) + TAIL
    text = template.format(a_extra="", start="y", transformation="") if "{" in template else template
    with pytest.raises(SspError, match=pattern):
        ssp.read_ssd(write(tmp_path / "u.ssd", text))


def test_validate_lists_problems_and_passes_good_files(tmp_path):
    assert ssp.validate(EXAMPLE) == []
    assert ssp.validate(DATA / "example" / "motor.ssv") == []
    path = write(tmp_path / "v.ssd", ssd_text(start="nonexistent", experiment=experiment(stop="0")))
    problems = ssp.validate(path)
    assert len(problems) == 2
    assert all(p.startswith(f"{path}:") for p in problems)


# --------------------------------------------------------------------------------------------
# Hostile XML
# --------------------------------------------------------------------------------------------


XXE_IN_CONTENT = """
  <ssd:System name="s"><ssd:Annotations>
    <ssc:Annotation type="com.example"><x xmlns="urn:x">&xxe;</x></ssc:Annotation>
  </ssd:Annotations></ssd:System>
"""


@pytest.mark.parametrize("where", ["content", "attribute"])
def test_external_entity_is_refused(tmp_path, where):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    text = ssd_text(XXE_IN_CONTENT if where == "content" else None)
    text = text.replace(
        "<ssd:SystemStructureDescription",
        f'<!DOCTYPE ssd:SystemStructureDescription [<!ENTITY xxe SYSTEM "file://{secret}">]>\n'
        "<ssd:SystemStructureDescription", 1).replace('name="t"', 'name="&xxe;"'
                                                      if where == "attribute" else 'name="t"')
    path = write(tmp_path / "xxe.ssd", text)
    # libxml2 itself refuses external entities in attributes; any DOCTYPE is refused after that
    with pytest.raises(SspError, match=r"xxe\.ssd: (line \d+: )?.*(DOCTYPE|external entity)") as info:
        ssp.read_ssd(path)
    assert "TOP-SECRET" not in str(info.value)
    assert ssp.validate(path) and "TOP-SECRET" not in "".join(ssp.validate(path))


def test_external_entity_in_ssv_is_refused(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    path = write(tmp_path / "x.ssv", f'<?xml version="1.0"?>\n<!DOCTYPE p [<!ENTITY x SYSTEM '
                 f'"file://{secret}">]>\n<ssv:ParameterSet version="1.0" name="&x;" '
                 'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">'
                 '<ssv:Parameters/></ssv:ParameterSet>')
    with pytest.raises(SspError) as info:
        ssp.read_ssv(path)
    assert "TOP-SECRET" not in str(info.value)


def test_billion_laughs_is_refused(tmp_path):
    entities = '<!ENTITY lol "lol">' + "".join(
        f'<!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">'
        for i in range(1, 10))
    text = ssd_text().replace(
        "<ssd:SystemStructureDescription",
        f"<!DOCTYPE ssd:SystemStructureDescription [{entities}]>\n"
        "<ssd:SystemStructureDescription", 1).replace('name="t"', 'name="&lol9;"')
    path = write(tmp_path / "lol.ssd", text)
    with pytest.raises(SspError, match=r"lol\.ssd"):
        ssp.read_ssd(path)


# --------------------------------------------------------------------------------------------
# Archives
# --------------------------------------------------------------------------------------------


def make_zip(path, members):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def test_open_ssp_accepts_archive_folder_and_ssd(tmp_path):
    extracted = []
    archive = make_zip(tmp_path / "s.ssp", {"SystemStructure.ssd": ssd_text(),
                                            "resources/a.fmu": b"x"})
    with ssp.open_ssp(archive) as ssd:
        assert ssd.name == "SystemStructure.ssd"
        assert (ssd.parent / "resources" / "a.fmu").read_bytes() == b"x"
        assert ssp.read_ssd(ssd).system_name == "s"
        extracted.append(ssd.parent)
    assert not extracted[0].exists()  # temporary folder removed
    with ssp.open_ssp(EXAMPLE.parent) as ssd:
        assert ssd == EXAMPLE.parent / "SystemStructure.ssd"
    with ssp.open_ssp(EXAMPLE) as ssd:
        assert ssd == EXAMPLE


def test_open_ssp_cleans_up_on_error(tmp_path):
    archive = make_zip(tmp_path / "s.ssp", {"SystemStructure.ssd": ssd_text()})
    seen = []
    with pytest.raises(RuntimeError):
        with ssp.open_ssp(archive) as ssd:
            seen.append(ssd.parent)
            raise RuntimeError("boom")
    assert not seen[0].exists()


def test_zip_without_ssd(tmp_path):
    archive = make_zip(tmp_path / "empty.ssp", {"resources/a.fmu": b"x"})
    with pytest.raises(SspError, match=r"empty\.ssp: archive holds no SystemStructure\.ssd"):
        with ssp.open_ssp(archive):
            pass
    nested = make_zip(tmp_path / "nested.ssp", {"sub/SystemStructure.ssd": ssd_text()})
    with pytest.raises(SspError, match="must be at the archive root"):
        with ssp.open_ssp(nested):
            pass
    with pytest.raises(SspError, match="folder holds no SystemStructure.ssd"):
        with ssp.open_ssp(tmp_path):
            pass
    with pytest.raises(SspError, match="not a valid SSP"):
        with ssp.open_ssp(write(tmp_path / "junk.ssp", "not a zip")):
            pass


@pytest.mark.parametrize("member", ["../evil.txt", "resources/../../evil.txt", "/tmp/evil.txt",
                                    "..\\evil.txt", "C:/evil.txt"])
def test_zip_slip_member_refused(tmp_path, member):
    work = tmp_path / "work"
    work.mkdir()
    archive = make_zip(work / "slip.ssp", {"SystemStructure.ssd": ssd_text(), member: b"pwned"})
    with pytest.raises(SspError, match=re.escape(f"unsafe archive member '{member}'")):
        with ssp.open_ssp(archive):
            pass
    assert not (tmp_path / "evil.txt").exists()


def test_symlink_member_refused(tmp_path):
    info = zipfile.ZipInfo("resources/link.fmu")
    info.create_system = 3
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    archive = tmp_path / "link.ssp"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd_text())
        zf.writestr(info, "/etc/passwd")
    with pytest.raises(SspError, match=r"unsafe archive member 'resources/link\.fmu': symbolic link"):
        with ssp.open_ssp(archive):
            pass


def test_oversized_archive_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(ssp, "MAX_UNCOMPRESSED_SIZE", len(ssd_text()) + 1000)
    archive = make_zip(tmp_path / "big.ssp", {"SystemStructure.ssd": ssd_text(),
                                              "resources/big.fmu": b"0" * 5000})
    with pytest.raises(SspError, match=r"'resources/big\.fmu': total uncompressed size exceeds"):
        with ssp.open_ssp(archive):
            pass


def test_pack_ssp_round_trip(tmp_path):
    ssd = copy_example(tmp_path)
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    (fmus / "trajectory.fmu").write_bytes(b"dummy trajectory fmu")
    (fmus / "pd.fmu").write_bytes(b"dummy pd fmu")
    # the same FMU under two names: stored once
    (fmus / "dc_motor.fmu").write_bytes(b"dummy motor fmu")
    (fmus / "pd_copy.fmu").write_bytes(b"dummy pd fmu")
    original = ssp.read_ssd(ssd)
    out = tmp_path / "packed.ssp"
    ssp.pack_ssp(ssd, out, {
        "resources/trajectory.fmu": fmus / "trajectory.fmu",
        "resources/pd.fmu": fmus / "pd_copy.fmu",
        "resources/dc_motor.fmu": str(fmus / "dc_motor.fmu"),
    })
    with zipfile.ZipFile(out) as zf:
        names = sorted(zf.namelist())
        assert names == sorted(["SystemStructure.ssd", "resources/trajectory.fmu",
                                "resources/pd_copy.fmu", "resources/dc_motor.fmu",
                                "resources/trajectory.ssv", "resources/motor.ssv"])
        text = zf.read("SystemStructure.ssd").decode()
    root_tag = re.search(r"<ssd:SystemStructureDescription\b[^>]*>", text).group(0)
    assert "xmlns:osp=" in root_tag and "xmlns:dc=" in root_tag
    with ssp.open_ssp(out) as packed_ssd:
        assert_schema_valid(packed_ssd, "SystemStructureDescription.xsd")
        packed = ssp.read_ssd(packed_ssd)
        assert [c.source for c in packed.components] == [
            "resources/trajectory.fmu", "resources/pd_copy.fmu", "resources/dc_motor.fmu"]
        assert packed.component("motor1").bindings[0].source == "resources/motor.ssv"
        assert packed.source_path("controller").read_bytes() == b"dummy pd fmu"
        assert packed.connections == original.connections
        assert packed.experiment == original.experiment
        for a, b in zip(packed.components, original.components):
            assert a.connectors == b.connectors
            assert [x.parameter_set for x in a.bindings] == [x.parameter_set for x in b.bindings]
            assert [x.prefix for x in a.bindings] == [x.prefix for x in b.bindings]


def test_pack_ssp_stores_identical_fmus_once(tmp_path):
    ssd = write(tmp_path / "s.ssd", ssd_text())
    fmu = tmp_path / "shared.fmu"
    fmu.write_bytes(b"one fmu for both")
    out = tmp_path / "s.ssp"
    ssp.pack_ssp(ssd, out, {"a.fmu": fmu, "b.fmu": fmu})
    with zipfile.ZipFile(out) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/shared.fmu"]
    with ssp.open_ssp(out) as packed:
        system = ssp.read_ssd(packed)
        assert {c.source for c in system.components} == {"resources/shared.fmu"}


def test_pack_ssp_distinct_fmus_with_same_name(tmp_path):
    ssd = write(tmp_path / "s.ssd", ssd_text())
    (tmp_path / "x").mkdir()
    (tmp_path / "y").mkdir()
    (tmp_path / "x" / "m.fmu").write_bytes(b"first")
    (tmp_path / "y" / "m.fmu").write_bytes(b"second")
    out = tmp_path / "s.ssp"
    ssp.pack_ssp(ssd, out, {"a.fmu": tmp_path / "x" / "m.fmu", "b.fmu": tmp_path / "y" / "m.fmu"})
    with ssp.open_ssp(out) as packed:
        system = ssp.read_ssd(packed)
        assert system.source_path("a").read_bytes() == b"first"
        assert system.source_path("b").read_bytes() == b"second"


def test_pack_ssp_missing_fmu(tmp_path):
    ssd = write(tmp_path / "s.ssd", ssd_text())
    with pytest.raises(SspError, match=r"FMU for source 'a\.fmu' not found") as info:
        ssp.pack_ssp(ssd, tmp_path / "s.ssp", {})
    assert info.value.component == "a"
    assert not (tmp_path / "s.ssp").exists()


def test_pack_ssp_moves_osp_namespace_to_root(tmp_path):
    exp = """
  <ssd:DefaultExperiment startTime="0" stopTime="1"><ssd:Annotations>
    <ssc:Annotation type="com.opensimulationplatform">
      <o:Algorithm xmlns:o="http://opensimulationplatform.com/SSP/OSPAnnotations">
        <o:FixedStepAlgorithm baseStepSize="0.5"/></o:Algorithm>
    </ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>
"""
    text = ssd_text(experiment=exp).replace(
        '    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"\n', "")
    ssd = write(tmp_path / "s.ssd", text)
    assert ssp.read_ssd(ssd).experiment.step_size == 0.5
    for name in ("a.fmu", "b.fmu"):
        (tmp_path / name).write_bytes(name.encode())
    out = tmp_path / "s.ssp"
    ssp.pack_ssp(ssd, out, {})  # sources resolved next to the .ssd
    with zipfile.ZipFile(out) as zf:
        packed = zf.read("SystemStructure.ssd").decode()
    root_tag = re.search(r"<ssd:SystemStructureDescription\b[^>]*>", packed).group(0)
    assert 'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"' in root_tag
    assert packed.count("xmlns:osp=") == 1 and "<osp:Algorithm>" in packed


def test_pack_ssp_quotes_file_names_in_uris(tmp_path):
    ssd = write(tmp_path / "s.ssd", ssd_text())
    (tmp_path / "motor #1.fmu").write_bytes(b"first")
    (tmp_path / "M.fmu").write_bytes(b"second")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "m.fmu").write_bytes(b"third")
    out = tmp_path / "s.ssp"
    ssp.pack_ssp(ssd, out, {"a.fmu": tmp_path / "motor #1.fmu", "b.fmu": tmp_path / "M.fmu"})
    with ssp.open_ssp(out) as packed:
        system = ssp.read_ssd(packed)
        assert system.component("a").source == "resources/motor%20%231.fmu"
        assert system.source_path("a").read_bytes() == b"first"
    # names differing only in case are kept apart (case-insensitive file systems)
    ssp.pack_ssp(ssd, out, {"a.fmu": tmp_path / "M.fmu", "b.fmu": tmp_path / "sub" / "m.fmu"})
    with zipfile.ZipFile(out) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/M.fmu",
                                         "resources/m_2.fmu"]


def test_written_xml_declaration_uses_double_quotes(tmp_path):
    ssp.write_ssv(ParameterSet("p"), tmp_path / "p.ssv")
    assert (tmp_path / "p.ssv").read_text().startswith('<?xml version="1.0" encoding="UTF-8"?>\n')


def test_write_ssd_refuses_order_names_with_spaces(tmp_path):
    system = SystemStructure("n", None, tmp_path, "s", components=(Component("a b", "a.fmu"),),
                             experiment=Experiment(order=("a b",)))
    with pytest.raises(SspError, match="must not contain spaces"):
        ssp.write_ssd(system, tmp_path / "s.ssd")


# --------------------------------------------------------------------------------------------
# Interoperability: libcosim reads what we write (step size from the OSP annotation)
# --------------------------------------------------------------------------------------------

GAIN_FMU_SOURCE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Gain(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.k = 2.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        self.y = self.k * self.u
        return True
'''


@pytest.fixture
def gain_fmu(tmp_path):
    pytest.importorskip("pythonfmu")
    import subprocess
    import sys
    src = write(tmp_path / "Gain.py", GAIN_FMU_SOURCE)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(src), "-d", str(tmp_path)],
                   check=True, capture_output=True, timeout=120)
    return tmp_path / "Gain.fmu"


def test_libcosim_reads_written_and_packed_files(tmp_path, gain_fmu):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.ERROR)

    folder = tmp_path / "sys"
    folder.mkdir()
    (folder / "Gain.fmu").write_bytes(gain_fmu.read_bytes())
    params = ParameterSet("p", (ParameterValue("k", "Real", 3.0),))
    ssp.write_ssv(params, folder / "p.ssv")
    connectors = (Connector("u", "input"), Connector("y", "output"), Connector("k", "parameter"))
    system = SystemStructure(
        "interop", None, folder, "sys",
        components=(Component("a", "Gain.fmu", connectors=connectors,
                              bindings=(ParameterBinding("p.ssv", "", params),)),
                    Component("b", "Gain.fmu", connectors=connectors)),
        connections=(Connection("a", "y", "b", "u", LinearTransformation(2.0, 1.0)),),
        experiment=Experiment(0.0, 1.0, 0.25, "jacobi", ("a", "b"),
                              (TrackingError("e", "a.y", "b.y", "1", 1.0),)))
    ssp.write_ssd(system, folder / "SystemStructure.ssd")

    execution = CosimExecution.from_ssp_file(str(folder))
    assert execution.step()
    assert execution.status().current_time == 250_000_000  # 0.25 s from osp:FixedStepAlgorithm

    out = tmp_path / "sys.ssp"
    ssp.pack_ssp(folder / "SystemStructure.ssd", out, {})
    with ssp.open_ssp(out) as ssd:
        packed = CosimExecution.from_ssp_file(str(ssd.parent))
        assert packed.step()
        assert packed.status().current_time == 250_000_000
        del packed
