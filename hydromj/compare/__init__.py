"""``python -m hydromj.compare [key=value ...]``: every method on the same rigs, tasks and seeds.

Methods (each an agent of :mod:`hydromj.agents.registry` on the same rig,
sensors and protocol): ``p_only``, ``admittance``, ``oracle``, ``srv`` (no
communication), ``srv_comm``, the central deep-RL policies ``ppo`` and ``sac``
(Stable-Baselines3 through the Gymnasium vector env) and the per-ram
``ippo`` / ``ippo_comm`` (independent PPO through the PettingZoo env, each ram
seeing only its own load cell, and with ``_comm`` its peers' messages). Cases:
the simulation rig's ``sine``, ``stiffness`` and ``stopstart`` tasks, the N = 3
chain (``sine``) and the two arms (``carry``). Every task runs baseline ->
learning -> exploit (stop-start included, so that every method learns before
it is judged).

Each deep-RL policy is trained on its case's own task, on training seeds
100 + s, through one fixed interface (observations / 10; actions of 5 mm,
clipped at +/- 50 mm: :mod:`hydromj.compare.cases`), then frozen and
evaluated on distinct evaluation trials per training seed; the stiffness and
stop-start cases also evaluate the sine-trained policies (``trained_on``).

Writes ``outdir/compare.csv``, ``compare.md`` (with an interquartile-mean
aggregate over cases and its stratified-bootstrap interval), ``compare.png``,
``learning_curves.png`` (exploit force against simulated seconds of
experience for every learner), ``compare.json`` and the trained policies
under ``outdir/policies/``. Its keys are :class:`CompareConfig`'s (``--help``
lists them; one-line error and exit 2 on anything else), e.g.
``methods=p_only,oracle cases=sine trials=20`` or ``budget=long``.
"""

from hydromj.compare.app import CompareConfig, check, main, options, quote_lists, run_comparison
from hydromj.compare.cases import CASES, DEEP_RL, METHODS, Case
from hydromj.compare.evaluation import LearningCurve, ThroughPolicyUnits, evaluate
from hydromj.compare.report import CSV_COLUMNS

__all__ = [
    "CASES",
    "CSV_COLUMNS",
    "DEEP_RL",
    "METHODS",
    "Case",
    "CompareConfig",
    "LearningCurve",
    "ThroughPolicyUnits",
    "check",
    "evaluate",
    "main",
    "options",
    "quote_lists",
    "run_comparison",
]
