"""Machine kinds are a registry (``hydromj.machines``): ``rig.kind=NAME`` selects one; nothing else branches on it.

* A kind registered from Python is built, checked and run by ``rig.kind=NAME`` with no edit elsewhere: a kind
  that builds the paper's rig under another name runs it bit for bit.
* Each kind checks its own keys (all of them are in the config, whatever the kind) and what its machine
  needs: two arms, no encoder imperfections on the arms, each ram resting inside its stroke.
* The agents are the machine's decision: two arms give two agents, or six with ``rig.agents=cylinders``.
* No module outside ``hydromj/machines`` compares with a kind's name (an AST scan).
"""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from support import names_in_code, scan_package

from hydromj import config, machines
from hydromj.machines import rams
from hydromj.runner import run

REPO = Path(__file__).resolve().parents[1]
SHORT = ["task=sine", "learn=false", "task.baseline_s=1", "record.mcap=false"]


def test_a_kind_registered_from_python_runs_with_no_edit_elsewhere(monkeypatch):
    monkeypatch.setattr(machines, "_KINDS", dict(machines._KINDS))  # the kind added here leaves with the test
    built = []

    def build(cfg, inputs):
        built.append(cfg.rig.kind)
        return dataclasses.replace(rams.build(cfg, inputs), kind="paper_pair")

    machines.register_kind(dataclasses.replace(rams.KIND, name="paper_pair", build=build))
    assert "paper_pair" in machines.names()
    paper = run(config.compose(SHORT), progress=False)
    pair = run(config.compose([*SHORT, "rig.kind=paper_pair"]), progress=False)
    assert built and set(built) == {"paper_pair"}
    assert np.array_equal(pair.trace["force"], paper.trace["force"])
    with pytest.raises(config.ConfigError, match="rig.kind=nope: allowed: rams, arms, paper_pair"):
        config.compose([*SHORT, "rig.kind=nope"])


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["rig.agents=bogus"], "rig.agents=bogus: allowed: arms, cylinders"),  # an arms key, on the ram rig
        (["rig.base_distance=-1"], "rig.base_distance=-1.0: must be a number > 0"),
        (["rig.first_node_x=nan"], "rig.first_node_x=nan: must be a finite number"),
        (["rig.node_stroke=[0.24,0.9]"], "rig.node_stroke=[0.24, 0.9]: ram2_cylinder rests at 0.9 m, outside"),
        (["rig=two_arms", "task=carry", "rig.n_rams=3"], "rig.n_rams=3: must be 2 for rig.kind=arms"),
        (
            ["rig=two_arms", "task=carry", "imperfections.encoder_bias=[0,0]"],
            "imperfections.encoder_bias=[0.0, 0.0]: not modelled for rig.kind=arms",
        ),
    ],
)
def test_each_kind_checks_its_own_keys_and_what_its_machine_needs(overrides, message):
    with pytest.raises(config.ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        config.compose([*SHORT, *overrides])


def test_the_agents_are_the_machines_decision():
    arms = ["rig=two_arms", "task=carry"]
    assert config.n_agents(config.compose([*SHORT, *arms])) == 2
    assert config.n_agents(config.compose([*SHORT, *arms, "rig.agents=cylinders"])) == 6
    assert config.n_agents(config.compose([*SHORT, "rig=chain", "rig.n_rams=3"])) == 3


def test_no_module_outside_the_machines_branches_on_a_kinds_name():
    names = set(machines.names())
    assert {"rams", "arms"} <= names
    found = scan_package(names, "machines", listed=False)
    assert not found, "ask the kind (hydromj.machines.get_kind), not its name:\n" + "\n".join(found)
    planted = ast.parse('if cfg.rig.kind == "arms":\n    pass\nif kind in ("rams",):\n    pass\n')
    assert [k for _, k in names_in_code(planted, names, listed=False)] == ["arms", "rams"]
