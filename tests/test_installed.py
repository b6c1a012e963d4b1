"""The artefact users install, tried from outside the source tree.

* The suite itself imports hydromj from the installed package (CI installs it
  non-editable and runs ``python -P -m pytest tests``, which keeps the cwd off
  ``sys.path``), so every other test exercises what users get.
* A wheel built from this tree holds every module of ``hydromj/`` and every
  shipped data file, and every module imports from it alone.
* Every shipped model, rig, task and study loads from the imported package.
* Every command-line entry point and example runs from a temporary cwd.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA_FOLDERS = ("assets", "rigs", "tasks", "studies")


def _env(pythonpath: str | None = None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONSTARTUP"} | {"MPLBACKEND": "Agg"}
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    return env


def _run(cmd: list[str], cwd: Path, pythonpath: str | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, env=_env(pythonpath), capture_output=True, text=True, timeout=timeout)


def test_the_suite_imports_the_installed_package():
    """Not the source tree: the tests would otherwise miss whatever the wheel leaves out."""
    import hydromj

    here = Path(hydromj.__file__).resolve()
    assert REPO / "hydromj" not in here.parents, (
        f"hydromj was imported from the source tree ({here}); install it non-editable "
        f"(pip install '.[test,cluster]') and run `python -P -m pytest tests` (see .ci/run)"
    )
    installed = {str(f) for f in importlib.metadata.distribution("hydromj").files or ()}
    assert "hydromj/__init__.py" in installed and "hydromj/deploy/physics.py" in installed


# ------------------------------------------------------------------ the wheel


def _copy_source(dest: Path) -> Path:
    ignore = shutil.ignore_patterns(
        ".venv",
        "build",
        "dist",
        "*.egg-info",
        "__pycache__",
        ".git",
        "tests",
        "outputs",
        "runs",
        ".pytest_cache",
        "MUJOCO_LOG.TXT",
        "*.pyc",
        ".hypothesis",
    )
    shutil.copytree(REPO, dest, ignore=ignore)
    return dest


@pytest.fixture(scope="session")
def wheel_site(tmp_path_factory) -> Path:
    """``pip install --no-deps <copy of this tree> --target site``: the wheel's files, unpacked.

    The tree is copied first so the build writes no build/ or egg-info into
    the working tree. Without setuptools in this interpreter pip builds in an
    isolated environment instead, which needs the package index; only if that
    fails too is the test skipped.
    """
    if importlib.util.find_spec("pip") is None:
        pytest.skip("pip is not available in this interpreter")
    root = tmp_path_factory.mktemp("install")
    src = _copy_source(root / "src")
    site = root / "site"
    isolated = importlib.util.find_spec("setuptools") is None
    cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "--disable-pip-version-check", "--quiet"]
    cmd += [] if isolated else ["--no-build-isolation", "--no-index"]
    res = _run(cmd + ["--target", str(site), str(src)], cwd=root, pythonpath="")
    if res.returncode != 0 and isolated:
        last = (res.stderr.strip().splitlines() or ["?"])[-1]
        pytest.skip(f"no setuptools here and the isolated build failed (offline?): {last}")
    assert res.returncode == 0, res.stdout + res.stderr
    return site.resolve()


def test_the_wheel_holds_every_module_and_data_file(wheel_site):
    modules = sorted(p.relative_to(REPO) for p in (REPO / "hydromj").rglob("*.py") if "__pycache__" not in p.parts)
    assert len(modules) > 40 and Path("hydromj/deploy/learner.py") in modules
    missing = [str(m) for m in modules if not (wheel_site / m).is_file()]
    assert not missing, f"modules left out of the wheel: {missing}"
    for folder in DATA_FOLDERS:
        shipped = sorted(p.name for p in (REPO / folder).iterdir() if p.is_file())
        assert shipped, folder
        missing = [f"{folder}/{name}" for name in shipped if not (wheel_site / "hydromj" / folder / name).is_file()]
        assert not missing, f"data files left out of the wheel: {missing}"


def test_every_module_imports_from_the_wheel_alone(wheel_site, tmp_path):
    """Each module of the unpacked wheel imports from the wheel alone, from another cwd.

    Each module must come from the wheel's folder: an editable install of this
    tree elsewhere on the path would otherwise supply what the wheel lacks.
    """
    script = (
        "import importlib, pkgutil, sys, hydromj\n"
        "assert hydromj.__file__.startswith(sys.argv[1]), hydromj.__file__\n"
        "names = [m.name for m in pkgutil.walk_packages(hydromj.__path__, 'hydromj.') "
        "if not m.name.endswith('__main__')]\n"
        "for name in names:\n"
        "    module = importlib.import_module(name)\n"
        "    assert module.__file__.startswith(sys.argv[1]), (name, module.__file__)\n"
        "print(len(names))\n"
    )
    res = _run([sys.executable, "-P", "-c", script, str(wheel_site)], cwd=tmp_path, pythonpath=str(wheel_site))
    assert res.returncode == 0, res.stderr
    assert int(res.stdout.split()[-1]) > 40


def test_the_wheel_runs_train_and_deploy_from_another_cwd(wheel_site, tmp_path):
    out = tmp_path / "train"
    res = _run(
        [sys.executable, "-m", "hydromj.train", "task=sine", "learn=false", "task.baseline_s=1", f"outdir={out}"],
        cwd=tmp_path,
        pythonpath=str(wheel_site),
    )
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "metrics.json").read_text())["phases"]["baseline"]["rms_force_N"] > 5.0
    out = tmp_path / "deploy"
    res = _run(
        [
            sys.executable,
            "-m",
            "hydromj.deploy",
            "task=sine",
            "comm=true",
            "task.baseline_s=0.5",
            "task.learn_s=0.5",
            "task.exploit_s=0.2",
            "record.mcap=false",
            f"outdir={out}",
        ],
        cwd=tmp_path,
        pythonpath=str(wheel_site),
    )
    assert res.returncode == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert [s["ram"] for s in metrics["deploy"]["learners"]] == [1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deploy", "train"]  # nothing else in the cwd


# ------------------------------------------------------- shipped data files


def test_every_shipped_model_and_config_loads():
    """From the imported package's own folders (the installed ones in CI), names as in the source tree."""
    import mujoco

    from hydromj import config, paths

    folders = {
        "assets": paths.assets_dir(),
        "rigs": paths.rigs_dir(),
        "tasks": paths.tasks_dir(),
        "studies": paths.studies_dir(),
    }
    for name, folder in folders.items():
        assert sorted(p.name for p in folder.iterdir() if p.is_file() and p.suffix in (".xml", ".yaml")) == sorted(
            p.name for p in (REPO / name).iterdir() if p.is_file()
        ), name
    for xml in sorted(folders["assets"].glob("*.xml")):
        model = mujoco.MjModel.from_xml_path(str(xml))
        assert model.nbody > 1, xml.name
    rig_tasks = {
        "simulation": ["sine"],
        "chain": ["sine"],
        "experimental": ["sine_rig", "stiffness", "stopstart", "chirp"],
        "two_arms": ["carry", "carry_stopstart"],
    }  # each task on the rig it is written for
    assert sorted(rig_tasks) == config.available_rigs()
    assert sorted({t for tasks in rig_tasks.values() for t in tasks}) == config.available_tasks()
    for rig, tasks in rig_tasks.items():
        for task in tasks:
            cfg = config.compose([f"rig={rig}", f"task={task}"])
            assert (cfg.rig.name, cfg.task.name) == (rig, task)
    for study in config.available_studies():
        assert config.compose([f"study={study}"], "study_app").study.name == study


# ------------------------------------------------------------- the examples

EXAMPLE_ARGS = {
    "attach_cylinders.py": ["--out", "arm.png", "--seconds", "1"],
    "sb3_sac.py": ["--steps", "300", "task.baseline_s=1", "task.learn_s=1", "task.exploit_s=1"],
    "ppo_vec.py": ["--steps", "2048", "--rigs", "4", "task.baseline_s=1", "task.learn_s=1", "task.exploit_s=1"],
}
"""Short arguments for every script in ``examples/`` (a new example must be added here)."""


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "examples").glob("*.py")))
def test_every_example_runs_from_another_cwd(name, tmp_path):
    assert name in EXAMPLE_ARGS, f"examples/{name}: give it short arguments in EXAMPLE_ARGS"
    res = _run([sys.executable, str(REPO / "examples" / name), *EXAMPLE_ARGS[name]], cwd=tmp_path, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    assert res.stdout.strip(), "an example prints what it measured"
