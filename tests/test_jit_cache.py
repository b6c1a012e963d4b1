"""numba's on-disk cache of the compiled kernel follows an edit of any module compiled into it.

numba itself checks only a cached function's own file; ``hydraulics.jit_cache`` derives the rest
from the compiled code. The end-to-end check runs a two-step kernel call in fresh processes on a copy
of the package with its own numba cache: cached when nothing changed, and after the volume law (in
``servo``, called from the kernel's step and its fault check) is edited, the edit in effect.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import hydromj
from hydromj.hydraulics import jit_cache, kernel, servo

# A two-step kernel call: the fluid catches up over the second step, then the fault check runs.
CHILD = """
import json
import mujoco
from hydromj.hydraulics import kernel
from hydromj.hydraulics.cylinder import Cylinder, HydraulicCylinders, SimulationDiverged
from hydromj.hydraulics.parameters import CylinderParameters

model = mujoco.MjModel.from_xml_string('''
<mujoco><option timestep="0.001"/>
  <worldbody><body><joint name="slide" type="slide" axis="1 0 0" range="0 0.61" damping="350"/>
    <geom type="box" size="0.05 0.05 0.05" mass="10"/></body></worldbody>
  <actuator><motor name="ram" joint="slide"/></actuator>
</mujoco>''')
data = mujoco.MjData(model)
data.qpos[0] = 0.3
cylinders = HydraulicCylinders(model, [Cylinder("ram", CylinderParameters())])
cylinders.reset(data)
fault = ""
try:
    cylinders.step(data, [0.31], n_steps=2)
except SimulationDiverged as error:
    fault = str(error)
stats = kernel.run_steps.stats
print(json.dumps({
    "kernel": kernel.__file__,
    "pressures": cylinders.pressures()[0, 0].tolist(),
    "fault": fault,
    "hits": sum(stats.cache_hits.values()),
    "misses": sum(stats.cache_misses.values()),
}))
"""

ROD_VOLUME = "prm[A2] * (prm[STROKE] - y) + prm[VLINE]"
NEGATIVE_ROD_VOLUME = "prm[A2] * (prm[STROKE] - y) - prm[VLINE] - 1.0"  # about -1 m^3 at any stroke


def _run(tree: Path, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-c", CHILD], cwd=tree, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert Path(out["kernel"]).is_relative_to(tree)  # the copy, not the tree under test
    return out


def test_an_edit_of_the_volume_law_reaches_the_cached_kernel(tmp_path):
    tree, cache = tmp_path / "tree", tmp_path / "numba"
    shutil.copytree(Path(hydromj.__file__).parent, tree / "hydromj", ignore=shutil.ignore_patterns("__pycache__"))
    first = _run(tree, cache)
    assert first["misses"] == 1 and first["hits"] == 0 and first["fault"] == ""
    again = _run(tree, cache)  # nothing changed: the kernel comes from the cache, with the same result
    assert again["hits"] == 1 and again["misses"] == 0
    assert again["pressures"] == first["pressures"] and again["fault"] == ""

    servo_py = tree / "hydromj" / "hydraulics" / "servo.py"
    source = servo_py.read_text()
    assert source.count(ROD_VOLUME) == 1
    servo_py.write_text(source.replace(ROD_VOLUME, NEGATIVE_ROD_VOLUME))
    edited = _run(tree, cache)
    assert edited["misses"] == 1 and edited["hits"] == 0  # compiled afresh
    assert kernel.FAULTS[2] in edited["fault"]  # the fault check's copy of the law is the new one
    assert edited["pressures"][1] != first["pressures"][1]  # and so is the step's (the rod side's stiffness)


def test_the_kernel_is_made_of_the_modules_its_compiled_code_reaches():
    """run_steps: every module it calls into or reads a value of (mujoco_c's symbols through an assignment, the
    indices through layout, the supply's through parameters); a helper: its own module and what it reads."""
    graph = jit_cache.compiled_modules(kernel.run_steps)

    def hydraulics(*names: str) -> set[str]:
        return {f"hydromj.hydraulics.{m}" for m in names}

    outside = {"hydromj.sensors", "hydromj.mujoco_c"}
    assert graph[kernel.run_steps] == hydraulics("kernel", "servo", "supply", "layout", "parameters") | outside
    assert graph[kernel._fault] == hydraulics("kernel", "servo", "layout")  # it calls servo.chamber_volumes
    assert graph[servo.chamber_volumes] == hydraulics("servo", "layout")  # the column indices
    assert graph[servo.signed_sqrt] == hydraulics("servo")
    assert graph[kernel._encoder_reading] == {"hydromj.sensors"}
