"""The documentation cannot rot: tutorials run, links and names resolve, the README's commands work.

* every code block of ``docs/tutorials/*.md`` runs, in order, from one scratch folder per page (``python``
  blocks as scripts, ``bash`` blocks with ``set -euo pipefail``): a tutorial is a test;
* every relative link of the README and of ``docs/**/*.md`` points at a file that exists, every repository
  path written in backticks (``scripts/x.py``) exists, and every dotted ``hydromj.*`` name in backticks
  imports;
* the README's run command (its first code block, less the installs) runs as shown; its test command is the
  one ``.ci/run`` calls;
* ``docs/make_figures.py`` writes what it says.
"""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = [README, *sorted(DOCS.rglob("*.md"))]
TUTORIALS = sorted((DOCS / "tutorials").glob("*.md"))
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
DOTTED = re.compile(r"`(hydromj(?:\.[A-Za-z_]\w*)+)")
REPO_PATH = re.compile(
    r"`((?:hydromj|scripts|tests|benchmarks|examples|assets|rigs|tasks|studies|docs|\.ci)/[\w./-]*\w)`"
)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"  # `python` is this one
    return env


def blocks(page: Path) -> list[tuple[str, str]]:
    """``(language, code)`` of every fenced block of ``page``."""
    return BLOCK.findall(page.read_text())


@pytest.mark.parametrize("page", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_every_code_block_of_a_tutorial_runs(page, tmp_path):
    found = blocks(page)
    assert found, f"{page.name}: no code blocks"
    for i, (language, code) in enumerate(found, 1):
        assert language in ("python", "bash"), f"{page.name} block {i}: ```{language} is not run; use python or bash"
        command = [sys.executable, "-c", code] if language == "python" else ["bash", "-euo", "pipefail", "-c", code]
        res = subprocess.run(command, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=900)
        assert res.returncode == 0, f"{page.name} block {i} failed:\n{code}\n--- stderr ---\n{res.stderr[-3000:]}"


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for name in parts[cut:]:
                obj = getattr(obj, name)
        except AttributeError:
            return False
        return True
    return False


def test_every_link_path_and_dotted_name_in_the_docs_resolves():
    broken = []
    for page in PAGES:
        text = page.read_text()
        prose = BLOCK.sub("", text)  # code blocks are run by the tests above; here, the prose
        for target in LINK.findall(prose):
            if re.match(r"[a-z]+://|mailto:|#", target):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            if not path.exists():
                broken.append(f"{page.relative_to(ROOT)}: link {target}")
        for repo_path in REPO_PATH.findall(prose):
            if not (ROOT / repo_path).exists():
                broken.append(f"{page.relative_to(ROOT)}: path {repo_path}")
        for dotted in set(DOTTED.findall(prose)):
            if not _resolves(dotted):
                broken.append(f"{page.relative_to(ROOT)}: name {dotted}")
    assert not broken, "\n".join(broken)


def test_the_readme_run_command_runs_and_its_test_command_is_the_ci_one(tmp_path):
    found = blocks(README)
    run_block, test_block = found[0][1], found[1][1]
    commands = [line for line in run_block.splitlines() if line.startswith("python -m hydromj")]
    assert commands, "the README's first block runs nothing"
    for command in commands:
        res = subprocess.run(command, shell=True, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, f"{command}\n{res.stderr[-2000:]}"
        assert "results written to" in res.stdout
    test_command = test_block.strip().splitlines()[-1].split("&&")[-1].strip()
    assert test_command in (ROOT / ".ci" / "run").read_text(), test_command


def test_every_command_in_the_readme_prose_composes(tmp_path):
    """The results table's full-size commands (run by ``scripts/reproduce_paper.py``, minutes each) are valid as
    written: each composes with ``--cfg job`` (every key and value checked, nothing run)."""
    prose = BLOCK.sub("", README.read_text())
    commands = re.findall(r"`(python -m hydromj\.\w+[^`]*)`", prose)
    assert len(commands) >= 5
    for command in commands:
        res = subprocess.run(
            f"{command} --cfg job", shell=True, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300
        )
        assert res.returncode == 0, f"{command}: {res.stderr[-1500:]}"
    assert list(tmp_path.iterdir()) == []


def test_make_figures_writes_what_it_says(tmp_path):
    script = DOCS / "make_figures.py"
    res = subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path)], env=_env(), capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr
    said = re.findall(r"``(\w+\.png)``", script.read_text().split('"""')[1].splitlines()[0])  # its first line
    assert said and sorted(p.name for p in tmp_path.iterdir()) == sorted(said)


def test_every_module_is_in_the_api_reference():
    """Each module of the installed package has a ``::: module`` directive in docs/reference/ (mkdocstrings then
    documents its public names; ``mkdocs build --strict`` in .ci/run fails on a docstring it cannot read)."""
    import pkgutil

    import hydromj

    modules = {m.name for m in pkgutil.walk_packages(hydromj.__path__, "hydromj.") if not m.name.endswith("__main__")}
    named = set()
    for page in (DOCS / "reference").glob("*.md"):
        named |= set(re.findall(r"^::: ([\w.]+)", page.read_text(), re.M))
    assert not sorted(modules - named), sorted(modules - named)
    assert not sorted(named - modules - {"hydromj"}), sorted(named - modules)
