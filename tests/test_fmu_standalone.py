"""Every FMU runs in FMPy's ``simulate_fmu`` in a fresh process that has not imported this project.

The child process (``sys.executable -c``, cwd in ``tmp_path``, ``PYTHONPATH`` removed) checks
that ``components``, ``fmus`` and ``orchestrator`` are not imported, extracts the FMU into a
folder of its own, simulates it, and reports on stdout (one JSON line after :data:`MARK`) the
results and the file of every module of ours that got imported. The parent checks that the
code that ran is the copy the FMU carries in ``resources/``, and that the outputs are finite and
physically plausible.

Which code is loaded: each FMU bundles its adapter and the ``components`` package under a
package of its own, ``deltacosim_<Model>_<hash>`` (see :mod:`fmus.build`), and pythonfmu puts the
FMU's ``resources`` folder at ``sys.path[0]``. So the code that runs is the FMU's own copy, and
the checkout's ``components``/``fmus``/``orchestrator`` (installed here in editable mode) are
never imported.

A second group of tests loads every FMU into *one* process, as a master (FMPy, libcosimpy)
does, with and without the checkout's import hook: every FMU runs, each from its own bundle.
(Before the bundles had names of their own, the first FMU loaded owned ``sys.modules['fmus']``
and the others failed to instantiate or silently ran another FMU's code.)
"""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmus.build import fmu_models

MODELS = fmu_models()
NAMES = sorted(MODELS)
REPO = Path(__file__).resolve().parent.parent
MARK = "STANDALONE-REPORT:"
OURS = ("components", "fmus", "orchestrator")
BUNDLE = "deltacosim_"  # prefix of the packages the FMUs carry
STOP = 0.05
DT = 1e-3

CHILD = r'''
import json, sys
OURS = %(ours)r
def ours():
    return sorted(m for m in sys.modules if m.split(".")[0] in OURS or m.startswith(%(bundle)r))
report = {"before_any_import": ours()}
assert not report["before_any_import"], report
from fmpy import extract, simulate_fmu
report["before_simulation"] = ours()
assert not report["before_simulation"], report
fmu, unzipdir, start_values = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
extract(fmu, unzipdir=unzipdir)
# A directory: simulate_fmu neither extracts again nor deletes it, so the files stay checkable.
result = simulate_fmu(unzipdir, stop_time=%(stop)r, output_interval=%(dt)r, start_values=start_values)
report["modules"] = {m: getattr(sys.modules[m], "__file__", None) for m in ours()}
report["sys_path_head"] = sys.path[:3]
report["result"] = {n: result[n].tolist() for n in result.dtype.names}
print(%(mark)r + json.dumps(report))
# Leave without interpreter finalization: a process with pythonfmu FMUs loaded now and then
# aborts while shutting down (under load; see README, "Traps"). Everything is printed by now.
import os; sys.stdout.flush(); os._exit(0)
''' % {"ours": OURS, "stop": STOP, "dt": DT, "mark": MARK, "bundle": BUNDLE}


def _env():
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env


def _run_child(code, args, cwd):
    assert not str(cwd).startswith(str(REPO)), "the child must run outside the checkout"
    proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"child exited {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(MARK)]
    assert len(lines) == 1, f"no report from the child\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    return json.loads(lines[0][len(MARK):])


def _inside(path, folder):
    try:
        Path(path).resolve().relative_to(Path(folder).resolve())
        return True
    except ValueError:
        return False


# -- plausibility, per model -----------------------------------------------------------------

def _check_dc_motor(r):
    # tau_ref = 0.5 N.m, speed 0: i -> tau_ref / Kt with L/R = 53 us, u_A = R tau_ref / Kt.
    assert r["tau"][0] == 0.0
    assert r["tau"][-1] == pytest.approx(0.5, rel=1e-9)
    assert r["i"][-1] == pytest.approx(0.5, rel=1e-9)
    assert r["u_A"][-1] == pytest.approx(3.4 * 0.5, rel=1e-9)


def _check_delta_robot(r):
    # Zero torque: the arms fall under gravity (angles are positive down) and the plate drops.
    for i in (1, 2, 3):
        q = np.array(r[f"q_{i}"])
        assert q[-1] > q[0] + 1e-3, f"q_{i} does not increase: {q[0]} -> {q[-1]}"
        assert np.all(np.diff(q) >= 0.0), f"q_{i} is not monotonic while falling from rest"
        assert r[f"qd_{i}"][-1] > 0.0
    assert r["z"][-1] < r["z"][0]
    assert r["x"][0] == pytest.approx(0.05, abs=1e-12)
    assert r["z"][0] == pytest.approx(-0.35, abs=1e-12)


def _check_trajectory(r):
    # t = 0: the start configuration (seed 002, plate at (0.05, 0, -0.35) m), at rest.
    assert r["time"][0] == 0.0
    assert r["q_d_1"][0] == pytest.approx(math.radians(38.57), abs=2e-4)
    assert r["q_d_2"][0] == pytest.approx(math.radians(49.86), abs=2e-4)
    assert r["q_d_3"][0] == pytest.approx(math.radians(49.86), abs=2e-4)
    assert r["q_d_2"][0] == pytest.approx(r["q_d_3"][0], abs=1e-12)
    for i in (1, 2, 3):
        assert r[f"qd_d_{i}"][0] == pytest.approx(0.0, abs=1e-9)
    assert (r["x_d"][0], r["y_d"][0], r["z_d"][0]) == pytest.approx((0.05, 0.0, -0.35), abs=1e-12)


def _check_pd(r):
    # tau = K_P (q_d - q) + K_D (qd_d - qd) with K_P = 18, K_D = 1.8: 18 * 0.1 on joint 1.
    assert np.allclose(r["tau_1"], 1.8, rtol=1e-12)
    assert np.all(np.array(r["tau_2"]) == 0.0) and np.all(np.array(r["tau_3"]) == 0.0)


def _check_disturbance(r):
    # tau_1 = a_1 sin(qd_1) = 0.4 sin(pi / 2).
    assert np.allclose(r["tau_1"], 0.4, rtol=1e-12)
    assert np.all(np.array(r["tau_2"]) == 0.0) and np.all(np.array(r["tau_3"]) == 0.0)


#: start values given to simulate_fmu and the plausibility check, per model (a model that is
#: not listed gets the generic checks only).
CASES = {
    "DcMotor": ({"tau_ref": 0.5, "omega": 0.0, "R": 3.4, "Kt": 1.0}, _check_dc_motor),
    "DeltaRobot": ({"tau_1": 0.0, "tau_2": 0.0, "tau_3": 0.0, "m_load": 0.0}, _check_delta_robot),
    "Trajectory": ({"t_f": 10.0, "t_start": 0.0}, _check_trajectory),
    "PD": ({"q_d_1": 0.1, "q_d_2": 0.0, "q_d_3": 0.0}, _check_pd),
    "Disturbance": ({"qd_1": math.pi / 2, "qd_2": 0.0, "qd_3": 0.0}, _check_disturbance),
}


@pytest.mark.parametrize("name", NAMES, ids=NAMES)
def test_fmu_runs_standalone_in_fmpy(name, fmu_paths, tmp_path):
    start_values, check = CASES.get(name, ({}, None))
    unzipdir = tmp_path / "unzip"
    report = _run_child(CHILD, [fmu_paths[name], unzipdir, json.dumps(start_values)], tmp_path)

    assert report["before_any_import"] == [] and report["before_simulation"] == []
    resources = unzipdir / "resources"
    modules = report["modules"]
    # The FMU's own resources folder is sys.path[0] (pythonfmu inserts it there), ahead of the
    # editable finder, which is consulted only after the whole of sys.path.
    assert Path(report["sys_path_head"][0]).resolve() == resources.resolve(), report["sys_path_head"]
    # The code that ran is the FMU's own bundle; nothing of the checkout was imported.
    assert not any(m.split(".")[0] in OURS for m in modules), sorted(modules)
    block_module = MODELS[name][1].__module__            # e.g. components.dc_motor
    bundled = [m for m in modules if m.endswith("." + block_module)]
    assert len(bundled) == 1 and bundled[0].startswith(f"{BUNDLE}{name}_"), sorted(modules)
    for module, file in modules.items():
        assert file is not None and _inside(file, resources), f"{module} loaded from {file}"
        assert not _inside(file, REPO), f"{module} loaded from the checkout: {file}"

    result = report["result"]
    t = np.array(result.pop("time"))
    assert t[0] == 0.0 and t[-1] == pytest.approx(STOP)
    assert len(t) == round(STOP / DT) + 1
    outputs = {p.name for p in MODELS[name][1].OUTPUTS}
    assert set(result) == outputs
    for var, values in result.items():
        assert np.all(np.isfinite(values)), f"{name}.{var} is not finite: {values}"
    if check is not None:
        check({"time": t.tolist(), **result})


# -- several FMUs in one process -------------------------------------------------------------

MULTI_CHILD = r'''
import json, sys
OURS = %(ours)r
mode = sys.argv[1]
if mode == "clean-importer":
    # An importer without this checkout installed: drop the setuptools editable finder.
    sys.meta_path[:] = [f for f in sys.meta_path if "Editable" not in getattr(f, "__name__", type(f).__name__)]
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
keep, runs = [], {}
for fmu, unzipdir in zip(sys.argv[2::2], sys.argv[3::2]):
    extract(fmu, unzipdir=unzipdir)
    md = read_model_description(unzipdir)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=md.modelName)
    keep.append(slave)        # never freeInstance(): pythonfmu libraries must stay loaded
    try:
        slave.instantiate(loggingOn=False)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, 1e-3)
        slave.terminate()
        slave.fmi2FreeInstance(slave.component)
        runs[md.modelName] = "ok"
    except Exception as e:
        runs[md.modelName] = f"{type(e).__name__}: {e}"
modules = {m: getattr(sys.modules[m], "__file__", None) for m in sorted(sys.modules)
           if m.split(".")[0] in OURS or m.startswith(%(bundle)r)}
print(%(mark)r + json.dumps({"runs": runs, "modules": modules}))
import os; sys.stdout.flush(); os._exit(0)  # see CHILD
''' % {"ours": OURS, "mark": MARK, "bundle": BUNDLE}

@pytest.fixture(scope="module", params=["clean-importer", "this-venv"])
def all_fmus_in_one_process(request, fmu_paths, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("multi")
    args = [request.param]
    dirs = {}
    for name in NAMES:
        dirs[name] = tmp / name
        args += [fmu_paths[name], dirs[name]]
    return _run_child(MULTI_CHILD, args, tmp), dirs


def test_all_fmus_run_in_one_process_without_the_checkout(all_fmus_in_one_process):
    report, dirs = all_fmus_in_one_process
    assert report["runs"] == {name: "ok" for name in NAMES}
    for module, file in report["modules"].items():
        assert not _inside(file, REPO), f"{module} ran from the checkout: {file}"
        assert any(_inside(file, d / "resources") for d in dirs.values()), f"{module}: {file}"


def test_each_fmu_runs_its_own_bundled_code_in_a_shared_process(all_fmus_in_one_process):
    report, dirs = all_fmus_in_one_process
    modules = report["modules"]
    assert not any(m.split(".")[0] in OURS for m in modules), sorted(modules)
    for name, (module, block) in MODELS.items():
        own = dirs[name] / "resources"
        mine = [m for m in modules if m.startswith(f"{BUNDLE}{name}_") and m.endswith("." + block.__module__)]
        assert len(mine) == 1 and _inside(modules[mine[0]], own), \
            f"{name}: {mine} not loaded from its own {own}"
