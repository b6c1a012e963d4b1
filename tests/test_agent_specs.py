"""What an agent is lives on its :class:`hydromj.agents.AgentSpec`, and a distribution adds one by entry point.

* A minimal distribution on the path (a module and its ``.dist-info`` with a ``hydromj.agents`` entry point)
  makes ``agent=NAME`` work in train, study, compare and deploy from the command line; the agent acts (its
  run differs from the P-only one by what its corrections imply) and the deployed run equals the trained one.
* A broken entry point is one line naming it, exit 2.
* The checks read capabilities, not names: a weight fault, ``init_from`` and deployment are refused for an
  agent whose spec lacks the capability, naming those that have it.
* No module outside ``hydromj/agents`` compares with, or lists, agent names (an AST scan).
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from support import names_in_code, scan_package

from hydromj import config
from hydromj.agents import AgentSpec, get_spec, names, register, specs
from hydromj.agents import spec as spec_mod
from hydromj.agents.base import FixedAgent

REPO = Path(__file__).resolve().parents[1]
PLUGIN = '''
import numpy as np
from hydromj.agents import AgentSpec
from hydromj.agents.base import FixedAgent


class Nudge(FixedAgent):
    """Ram 1's reference held 1 mm off the plan, the others on it."""

    def act(self, observation, explore=True):
        out = np.zeros((self.n_trials, self.n_rams))
        out[:, 0] = 0.001
        return out


SPEC = AgentSpec("nudge", Nudge, "ram 1 held 1 mm off its plan", deployable=True)
'''
SHORT = ["task=sine", "seed=3", "task.baseline_s=1", "task.learn_s=2", "task.exploit_s=1", "trials=2"]


def _distribution(folder: Path, entry: str = "plugin_nudge:SPEC") -> dict[str, str]:
    """``folder`` as an installed distribution ``nudge-agent`` with the entry point ``nudge = entry``; the env
    that puts it on the path."""
    (folder / "plugin_nudge.py").write_text(PLUGIN)
    info = folder / "nudge_agent-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: nudge-agent\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[hydromj.agents]\nnudge = {entry}\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(folder), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _cli(module: str, args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )


def _exploit_rms(folder: Path) -> float:
    metrics = json.loads((folder / "metrics.json").read_text())
    return float(metrics["summary"]["exploit"]["rms_force_N"]["median"])


def test_a_distributions_agent_works_in_train_study_compare_and_deploy(tmp_path):
    env = _distribution(tmp_path)
    out = tmp_path / "out"
    trained = _cli("hydromj.train", ["agent=nudge", *SHORT, "comm=true", f"outdir={out / 't'}"], tmp_path, env)
    assert trained.returncode == 0, trained.stderr
    benchmark = _cli("hydromj.train", ["agent=p_only", *SHORT, "comm=true", f"outdir={out / 'p'}"], tmp_path, env)
    assert benchmark.returncode == 0, benchmark.stderr
    # 1 mm on ram 1 alone squeezes the object by 1 mm more: its force moves by ~k x 1 mm (3 kN/m: 3 N).
    assert abs(_exploit_rms(out / "t") - _exploit_rms(out / "p")) > 1.0

    deployed = _cli(
        "hydromj.deploy",
        ["agent=nudge", *SHORT, "comm=true", "deploy.mode=lockstep", f"outdir={out / 'd'}"],
        tmp_path,
        env,
    )
    assert deployed.returncode == 0, deployed.stderr
    d, t = (json.loads((out / k / "metrics.json").read_text()) for k in ("d", "t"))
    assert d["phases"] == t["phases"]

    study = _cli(
        "hydromj.study",
        ["study=fig6", "agent=nudge", *SHORT[:-1], "trials=4", "study.block_trials=2", f"outdir={out / 's'}"],
        tmp_path,
        env,
    )
    assert study.returncode == 0, study.stderr
    assert "4 trials" in study.stdout

    compared = _cli(
        "hydromj.compare",
        ["methods=p_only,nudge", "cases=sine", "trials=2", "jobs=1", "curve_trials=2", f"outdir={out / 'c'}"],
        tmp_path,
        env,
    )
    assert compared.returncode == 0, compared.stderr
    rows = (out / "c" / "compare.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["p_only", "nudge"]

    refused = _cli("hydromj.deploy", ["agent=p_only", *SHORT, f"outdir={out / 'r'}"], tmp_path, env)
    assert refused.returncode == 2 and "deploy runs learners that act on their own sensors" in refused.stderr
    assert "(agent=srv, nudge, learn=true)" in refused.stderr, refused.stderr

    unknown = _cli("hydromj.train", ["agent=nudg", *SHORT, f"outdir={out / 'x'}"], tmp_path, env)
    assert unknown.returncode == 2 and "agent=nudg: allowed: p_only" in unknown.stderr
    assert unknown.stderr.strip().endswith(", nudge"), unknown.stderr


@pytest.mark.parametrize(
    "entry, message",
    [
        ("plugin_nudge:Nudge", "must be a hydromj.agents.AgentSpec, not a type"),
        ("plugin_nudge:NOTHING", "cannot be loaded (AttributeError"),
        ("no_such_module:SPEC", "cannot be loaded (ModuleNotFoundError"),
    ],
)
def test_a_broken_entry_point_is_one_line_naming_it(tmp_path, entry, message):
    env = _distribution(tmp_path, entry)
    proc = _cli("hydromj.train", ["agent=srv", *SHORT, f"outdir={tmp_path / 'x'}"], tmp_path, env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"entry point nudge = {entry}" in lines[0] and message in lines[0], lines


def test_the_checks_read_capabilities_not_names(monkeypatch):
    monkeypatch.setattr(spec_mod, "_REGISTRY", dict(spec_mod._REGISTRY))  # the agents added here leave with the test
    register(AgentSpec("still", FixedAgent, "holds the plan"))
    assert get_spec("still").factory is FixedAgent and "still" in names()
    weights = ["faults.weights_nonfinite.enabled=true", "faults.weights_nonfinite.start_s=1.5"]
    config.compose([*SHORT, "agent=srv", *weights])  # learns online: it has weights to corrupt
    with pytest.raises(config.ConfigError, match="no weights to corrupt; allowed with agent=srv and learn=true"):
        config.compose([*SHORT, "agent=still", *weights])
    with pytest.raises(config.ConfigError, match=r"agent=still has nothing to load \(allowed with agent=srv, ppo"):
        config.compose([*SHORT, "agent=still", f"init_from={__file__}"])
    register(AgentSpec("saved", FixedAgent, "evaluates a saved file", policy_suffix=".npz"))
    with pytest.raises(config.ConfigError, match=r"agent=saved needs a saved policy file \(.npz\)"):
        config.compose([*SHORT, "agent=saved"])
    assert [s.name for s in specs() if s.deployable] == ["srv"]


def test_no_module_outside_the_agents_branches_on_or_lists_agent_names():
    agent_names = {m for s in specs() for m in (s.name, *s.methods)}
    assert {"srv", "srv_comm", "ppo", "ippo_comm", "p_only"} <= agent_names
    found = scan_package(agent_names, "agents", listed=True)
    assert not found, "branch on the agent's spec (hydromj.agents.get_spec), not its name:\n" + "\n".join(found)
    # The scan sees what it looks for.
    planted = ast.parse('if cfg.agent != "srv":\n    pass\nLISTED = ("ppo", "sac")\n')
    assert [name for _, name in names_in_code(planted, agent_names, listed=True)] == ["srv", "ppo", "sac"]
