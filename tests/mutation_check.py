"""Mutation check: do the tests catch plausible one-line bugs?

Not part of the test suite (it takes a while). For every entry of
:data:`MUTANTS` it copies the repository (without ``.git``, virtual
environments and outputs) into a temporary folder, applies that one-line bug,
runs the tests named for it against the copy, and reports whether they failed
(the bug is *killed*) or passed (it *survived*: a hole in the suite). The
unmutated copy is checked first: its selected tests must pass.

Usage::

    python tests/mutation_check.py              # all mutants, 2 at a time
    python tests/mutation_check.py --jobs 1 --only srv,comm
    python tests/mutation_check.py --list

Keep :data:`MUTANTS` growing with the code: each new formula, sign, index,
seed offset, window or config key deserves the one-line bug a tired developer
would write, and a test that kills it.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
IGNORE = shutil.ignore_patterns(
    ".git",
    ".venv",
    "venv",
    "outputs",
    "runs",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    "MUJOCO_LOG.TXT",
    "*.pyc",
    ".hypothesis",
)


@dataclasses.dataclass(frozen=True)
class Mutant:
    """One plausible bug: replace ``old`` (which must occur exactly once) by ``new`` in ``path``."""

    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    """pytest arguments selecting the tests that should catch it (files, node ids, ``-k`` expressions)."""


H = "tests/test_hydraulics.py"
RIG = "tests/test_rig.py"
SRV = "tests/test_srv.py"
SAFE = "tests/test_safety.py"
MET = "tests/test_metrics.py"
PROT = "tests/test_protocol.py"
SENS = "tests/test_sensors.py"
REC = "tests/test_recording.py"
STUDY = "tests/test_study.py"
ENVS = "tests/test_envs.py"
FLT = "tests/test_faults.py"
DEP = "tests/test_deploy.py"
IDT = "tests/test_identify.py"
FID = "tests/test_fidelity.py"
CFG = "tests/test_config.py"
EXP = "tests/test_experimental.py"
LRUN = "tests/test_learning_run.py"
JIT = "tests/test_jit_cache.py"
REG = "tests/test_regression.py"
AGT = "tests/test_agents.py"
SPEC = "tests/test_agent_specs.py"
MACH = "tests/test_machines.py"
VEC = "tests/test_vector_env.py"
CPL = "tests/test_coupling.py"
PEER = "tests/test_peer_exudyn.py"
API = "tests/test_docs_api.py"
TUT = "tests/test_docs_tutorials.py"

MUTANTS: list[Mutant] = [
    # ------------------------------------------------- hydraulics beyond the paper
    Mutant(
        "laminar law square root of the sum",
        "hydromj/hydraulics/servo.py",
        "dp / (dp * dp + laminar_pressure * laminar_pressure) ** 0.25",
        "dp / (dp * dp + laminar_pressure * laminar_pressure) ** 0.5",
        (FID,),
    ),
    Mutant(
        "cavitation floor only on the cap side",
        "hydromj/hydraulics/servo.py",
        "    if p2 < prm[PCAV]:\n        p2 = prm[PCAV]\n        clips += 1\n",
        "",
        (FID,),
    ),
    Mutant(
        "clips not counted",
        "hydromj/hydraulics/kernel.py",
        "clips[b] += clipped",
        "clips[b] += 0",
        (FID,),
    ),
    Mutant(
        "internal leakage rod to cap",
        "hydromj/hydraulics/servo.py",
        "leak_in = prm[CI] * (p1 - p2)",
        "leak_in = prm[CI] * (p2 - p1)",
        (FID,),
    ),
    Mutant(
        "external leakage from the cap only",
        "hydromj/hydraulics/servo.py",
        "k2 * (prm[A2] * v - q2 + leak_in - prm[CE] * (p2 - prm[PR]))",
        "k2 * (prm[A2] * v - q2 + leak_in)",
        (FID,),
    ),
    Mutant(
        "overlap opens the P->A edge early",
        "hydromj/hydraulics/servo.py",
        "forward = max(xv - xo, 0.0)",
        "forward = max(xv, 0.0)",
        (FID,),
    ),
    Mutant(
        "null bias ignored",
        "hydromj/hydraulics/servo.py",
        "prm[KV] * wv * wv * (u + prm[U0]) - wv",
        "prm[KV] * wv * wv * u - wv",
        (FID,),
    ),
    Mutant(
        "spool limit leaves the velocity",
        "hydromj/hydraulics/servo.py",
        "            xv = math.copysign(prm[XMAX], xv)\n            vv = 0.0",
        "            xv = math.copysign(prm[XMAX], xv)",
        (FID,),
    ),
    Mutant(
        "air compliance without 1/n",
        "hydromj/hydraulics/servo.py",
        "compliance += prm[XA] / (n * absolute)",
        "compliance += prm[XA] / absolute",
        (FID,),
    ),
    Mutant(
        "hose compliance ignored",
        "hydromj/hydraulics/servo.py",
        "compliance = 1.0 / prm[BETA] + 1.0 / prm[BHOSE]",
        "compliance = 1.0 / prm[BETA]",
        (FID,),
    ),
    Mutant(
        "Stribeck exponent not squared",
        "hydromj/hydraulics/servo.py",
        "math.exp(-((v / prm[VS]) ** 2))",
        "math.exp(-abs(v / prm[VS]))",
        (FID,),
    ),
    Mutant(
        "friction level without the gear",
        "hydromj/hydraulics/kernel.py",
        "level = friction_base[i, 0] + friction_base[i, 1] *",
        "level = friction_base[i, 0] + 0.5 *",
        (FID,),
    ),
    Mutant(
        "viscous seal friction not added",
        "hydromj/hydraulics/cylinder.py",
        "model.dof_damping[index] += gear * gear * prm.viscous_friction",
        "model.dof_damping[index] += 0.0",
        (FID,),
    ),
    Mutant(
        "friction constraint left soft",
        "hydromj/hydraulics/cylinder.py",
        "                    model.dof_solimp[index] = FRICTION_SOLIMP\n",
        "",
        (FID,),
    ),
    Mutant(
        "sample-and-hold off by one",
        "hydromj/hydraulics/kernel.py",
        "if wiring[b, c, 3] >= wiring[b, c, 2]:",
        "if wiring[b, c, 3] > wiring[b, c, 2]:",
        (FID, CPL),
    ),
    Mutant(
        "DAC quantisation skipped",
        "hydromj/hydraulics/kernel.py",
        "servo.servo_command(stroke_references[k, b, c], measured, prm), prm[servo.DAC]",
        "servo.servo_command(stroke_references[k, b, c], measured, prm), 0.0",
        (FID,),
    ),
    Mutant(
        "accumulator compliance without 1/n",
        "hydromj/hydraulics/supply.py",
        "c += accumulator_gas_volume(p, prm) / (prm[NGAS] * (p + prm[PATM]))",
        "c += accumulator_gas_volume(p, prm) / (p + prm[PATM])",
        (FID,),
    ),
    Mutant(
        "supply demand ignored",
        "hydromj/hydraulics/supply.py",
        "rate = q_pump - q_relief - demand",
        "rate = q_pump - q_relief",
        (FID,),
    ),
    Mutant(
        "relief valve never opens",
        "hydromj/hydraulics/supply.py",
        "    if p <= prm[PRELIEF]:\n        return 0.0, 0.0",
        "    if True:\n        return 0.0, 0.0",
        (FID,),
    ),
    Mutant(
        "pressure sensors swapped",
        "hydromj/hydraulics/kernel.py",
        "sensordata[pressure_adr[b, c, j]] = states[b, c, j]",
        "sensordata[pressure_adr[b, c, j]] = states[b, c, 1 - j]",
        (FID,),
    ),
    Mutant("end stops left soft", "assets/ram.xml", 'solreflimit="0.002 1" solimplimit="0.99 0.999 0.001"', "", (FID,)),
    # ------------------------------------------------------------ hydraulics
    Mutant(
        "spool damping zeta*w instead of 2 zeta*w",
        "hydromj/hydraulics/servo.py",
        "2.0 * prm[ZV] * wv,",
        "prm[ZV] * wv,",
        (H,),
    ),
    Mutant(
        "spool drive missing one wv",
        "hydromj/hydraulics/servo.py",
        "prm[KV] * wv * wv,  # spool drive per volt",
        "prm[KV] * wv,  # spool drive per volt",
        (H,),
    ),
    Mutant(
        "cap volume without line volume doubled",
        "hydromj/hydraulics/servo.py",
        "return prm[A1] * y + prm[VLINE], ",
        "return prm[A1] * y + 2.0 * prm[VLINE], ",
        (H,),
    ),
    Mutant(
        "rod volume uses L + y",
        "hydromj/hydraulics/servo.py",
        "prm[A2] * (prm[STROKE] - y) + prm[VLINE]",
        "prm[A2] * (prm[STROKE] + y) + prm[VLINE]",
        (H,),
    ),
    Mutant(
        "rod swept flow uses A1",
        "hydromj/hydraulics/servo.py",
        "a2 * v,  # rod side",
        "a1 * v,  # rod side",
        (H,),
    ),
    Mutant(
        "rod port drains to Ps+Pr (return pressure sign)",
        "hydromj/hydraulics/servo.py",
        "k * signed_sqrt(p2 - pr)",
        "k * signed_sqrt(p2 + pr)",
        (H,),
    ),
    Mutant(
        "negative spool: ports swapped",
        "hydromj/hydraulics/servo.py",
        "return k * signed_sqrt(p1 - pr), k * signed_sqrt(ps - p2)",
        "return k * signed_sqrt(ps - p2), k * signed_sqrt(p1 - pr)",
        (H,),
    ),
    Mutant(
        "orifice coefficient sqrt(1/rho)",
        "hydromj/hydraulics/servo.py",
        "prm[CV] * prm[W] * math.sqrt(2.0 / prm[RHO]),  # orifice",
        "prm[CV] * prm[W] * math.sqrt(1.0 / prm[RHO]),  # orifice",
        (H,),
    ),
    Mutant(
        "RK4 weight of stage 2 is 1",
        "hydromj/hydraulics/servo.py",
        "x[i, j] = x[i, j] + w * (a[i, j] + 2.0 * b[i, j]",
        "x[i, j] = x[i, j] + w * (a[i, j] + b[i, j]",
        (H,),
    ),
    Mutant(
        "piston force A1 P1 + A2 P2",
        "hydromj/hydraulics/servo.py",
        "return prm[A1] * state[P1] - prm[A2] * state[P2]",
        "return prm[A1] * state[P1] + prm[A2] * state[P2]",
        (H,),
    ),
    Mutant(
        "servo command not clipped below",
        "hydromj/hydraulics/servo.py",
        "return min(max(u, -prm[UMAX]), prm[UMAX])",
        "return min(u, prm[UMAX])",
        (H,),
    ),
    Mutant(
        "rod chamber flow sign",
        "hydromj/hydraulics/servo.py",
        "rod_stiffness * (rod_flow - q2)",
        "rod_stiffness * (q2 - rod_flow)",
        (H,),
    ),
    Mutant(
        "balanced pressures use A1",
        "hydromj/hydraulics/parameters.py",
        "p1 = total * self.annulus_area / (",
        "p1 = total * self.piston_area / (",
        (H,),
    ),
    Mutant(
        "fastest mode A1 not squared",
        "hydromj/hydraulics/parameters.py",
        "* (self.piston_area**2 / v1",
        "* (self.piston_area / v1",
        (H,),
    ),
    Mutant(
        "stability limit 10x",
        "hydromj/hydraulics/parameters.py",
        "STABILITY_LIMIT = 2.0",
        "STABILITY_LIMIT = 20.0",
        (H, "tests/test_cli.py"),
    ),
    # ------------------------------------------------------------- simulator
    Mutant(
        "P loop ignores the encoder",
        "hydromj/hydraulics/kernel.py",
        "servo.servo_command(stroke_references[k, b, c], measured, prm),",
        "servo.servo_command(stroke_references[k, b, c], y, prm),",
        (SENS,),
    ),
    Mutant(
        "continuous P loop ignores the encoder",
        "hydromj/hydraulics/kernel.py",
        "servo.servo_command(reference, measured, prm)",
        "servo.servo_command(reference, y_mid, prm)",
        (SENS,),
    ),
    # --------------------------------------------------------------- sensors
    Mutant(
        "filter second pole term",
        "hydromj/sensors.py",
        "state[b, 1] = ade[b] * y1 + e[b] * y2 + g2[b] * u",
        "state[b, 1] = e[b] * y1 + e[b] * y2 + g2[b] * u",
        (EXP, SENS),
    ),
    Mutant(
        "encoder truncates instead of rounding",
        "hydromj/sensors.py",
        "np.floor(value / resolution + 0.5)",
        "np.floor(value / resolution)",
        (EXP, SENS),
    ),
    # ---------------------------------------------------------------- runner
    Mutant(
        "runner never filters the load cell",
        "hydromj/runner.py",
        "cell = self._measure(raw_force)",
        "force = raw_force",
        (SENS,),
    ),
    Mutant(
        "encoder drift not multiplied by time",
        "hydromj/runner.py",
        "self._bias + self._drift * times[0] + self._slip",
        "self._bias + self._drift + self._slip",
        (SENS,),
    ),
    Mutant(
        "encoder slip ignored", "hydromj/runner.py", "times[0] + self._slip * self._travelled\n", "times[0]\n", (SENS,)
    ),
    Mutant(
        "encoder slip on signed travel",
        "hydromj/runner.py",
        "self._travelled += np.abs(np.diff(",
        "self._travelled += (np.diff(",
        (SENS,),
    ),
    Mutant(
        "input scale ignored on the previous force",
        "hydromj/agents/srv.py",
        "np.multiply(previous_force, self.settings.input_scale, out=inputs[..., 2, 0])",
        "np.multiply(previous_force, 1.0, out=inputs[..., 2, 0])",
        (SRV,),
    ),
    Mutant(
        "previous force is the current one",
        "hydromj/runner.py",
        "previous_force=self.instant.force,",
        "previous_force=force[-1].copy(),",
        (PROT, ENVS),
    ),
    Mutant(
        "trajectory error from the true position",
        "hydromj/runner.py",
        "trajectory_error=reference[-1] - measured,",
        "trajectory_error=reference[-1] - position[-1],",
        (SENS,),
    ),
    Mutant(
        "weights also update while exploiting",
        "hydromj/protocol.py",
        'updates=name == "learning"',
        'updates=name != "baseline"',
        (PROT,),
    ),
    Mutant(
        "runaway threshold doubled",
        "hydromj/runner.py",
        "hit = (np.abs(cell) >= self.max_force).any(axis=2)",
        "hit = (np.abs(cell) >= 2 * self.max_force).any(axis=2)",
        (PROT, LRUN),
    ),
    Mutant(
        "skewed ram follows the plan at negative time",
        "hydromj/runner.py",
        "self._profile(np.maximum(times - s, 0.0), **self._args)",
        "self._profile(times - s, **self._args)",
        (EXP,),
    ),
    Mutant(
        "correction subtracted from the reference",
        "hydromj/rig.py",
        "        x += correction\n",
        "        x -= correction\n",
        (PROT,),
    ),
    # -------------------------------------------------------------- learning
    Mutant(
        "comm period ignores the learning rate",
        "hydromj/learning.py",
        "int(round(cfg.comm.period_s * rate_hz))",
        "int(round(cfg.comm.period_s * 100.0))",
        (PROT, "tests/test_comm.py"),
    ),
    Mutant(
        "actuator error without the correction",
        "hydromj/learning.py",
        "actuator_error_mm = to_mm * (trajectory_error + correction)",
        "actuator_error_mm = to_mm * trajectory_error",
        ("tests/test_comm.py",),
    ),
    Mutant(
        "penalty correction in metres",
        "hydromj/learning.py",
        "self.comm.penalties(actuator_error_mm, to_mm * correction)",
        "self.comm.penalties(actuator_error_mm, correction)",
        ("tests/test_comm.py",),
    ),
    Mutant(
        "penalty added instead of subtracted",
        "hydromj/learning.py",
        "return r - penalty, {",
        "return r + penalty, {",
        ("tests/test_comm.py", ENVS),
    ),
    Mutant(
        "exploit_noise ignored",
        "hydromj/learning.py",
        "explore=update or self.exploit_noise",
        "explore=update",
        (PROT,),
    ),
    # (Not listed: dropping the learn mask of triggered rams is an equivalent mutant: the intervention
    # that follows overwrites those rams' weights anyway.)
    Mutant(
        "rollback window ignores the learning rate",
        "hydromj/learning.py",
        "float(self.cfg.learn.rollback_window_s) * rate_hz",
        "float(self.cfg.learn.rollback_window_s) * 100.0",
        (SAFE,),
    ),
    # ------------------------------------------------------------------- srv
    Mutant(
        "Eq. 7 without sigma",
        "hydromj/agents/srv.py",
        "output_step = s.output_rate * p.sigma  #",
        "output_step = s.output_rate + 0.0 * p.sigma  #",
        (SRV,),
    ),
    Mutant(
        "r - r_hat instead of its sign",
        "hydromj/agents/srv.py",
        "srv_error = np.subtract(estimator_error > 0, estimator_error < 0, dtype=np.float64)",
        "srv_error = estimator_error.copy()",
        (SRV,),
    ),
    Mutant(
        "estimator ascends its error",
        "hydromj/agents/srv.py",
        "estimator_error = np.asarray(reinforcement, dtype=np.float64) - p.r_hat_value",
        "estimator_error = p.r_hat_value - np.asarray(reinforcement, dtype=np.float64)",
        (SRV,),
    ),
    Mutant(
        "masked rams' estimators still learn",
        "hydromj/agents/srv.py",
        "            estimator_error *= keep\n",
        "",
        (SRV, SAFE),
    ),
    Mutant(
        "hidden layer reads the bias input twice",
        "hydromj/agents/srv.py",
        "np.multiply(previous_force, self.settings.input_scale, out=inputs[..., 2, 0])",
        "np.multiply(previous_force, self.settings.input_scale, out=inputs[..., 1, 0])",
        (SRV,),
    ),
    Mutant(
        "input layer learns at the output rate",
        "hydromj/agents/srv.py",
        'w["w0"] += s.input_rate * grads["w0"]',
        'w["w0"] += s.output_rate * grads["w0"]',
        (SRV,),
    ),
    Mutant(
        "estimator hidden layer at the input rate",
        "hydromj/agents/srv.py",
        'w["v0"] += s.estimator_rate * grads["v0"]',
        'w["v0"] += s.input_rate * grads["v0"]',
        (SRV,),
    ),
    Mutant(
        "trial offset ignored by the learner streams",
        "hydromj/agents/srv.py",
        "np.random.SeedSequence((seed, trial_offset + b))",
        "np.random.SeedSequence((seed, b))",
        (SRV, STUDY),
    ),
    Mutant(
        "weights start in [0, a]",
        "hydromj/agents/srv.py",
        "rng.uniform(-a, a, size=",
        "rng.uniform(0.0, a, size=",
        (SRV,),
    ),
    Mutant(
        "sigma scale ignored",
        "hydromj/agents/srv.py",
        "sigma = self.settings.exploration_scale * (1.0 - r_hat_value)",
        "sigma = 1.0 - r_hat_value",
        (SRV,),
    ),
    Mutant(
        "correction gain ignored",
        "hydromj/agents/srv.py",
        "return self.settings.correction_gain * action_mm\n",
        "return 1e-3 * action_mm\n",
        (SRV,),
    ),
    # ------------------------------------------------------------------ comm
    Mutant(
        "ram receives its own error",
        "hydromj/agents/comm.py",
        "incoming = np.broadcast_to(actuator_errors_mm[:, None, :], ok.shape)",
        "incoming = np.broadcast_to(actuator_errors_mm[:, :, None], ok.shape)",
        ("tests/test_comm.py", SRV),
    ),
    Mutant(
        "a lost message leaves zero",
        "hydromj/agents/comm.py",
        "self.received = np.where(newer, values, self.received)",
        "self.received = np.where(newer, values, 0.0)",
        ("tests/test_comm.py",),
    ),
    Mutant(
        "comm period off by one",
        "hydromj/agents/comm.py",
        "if instant % self.period_instants:",
        "if instant % (self.period_instants + 1):",
        ("tests/test_comm.py", SRV),
    ),
    Mutant(
        "penalty before the first message",
        "hydromj/agents/reward.py",
        "return np.where(has_message.any(axis=2), penalty, 0.0)",
        "return penalty",
        ("tests/test_comm.py", SRV),
    ),
    Mutant(
        "drop streams ignore the trial offset",
        "hydromj/agents/comm.py",
        "np.random.SeedSequence((seed, trial_offset + b, 1))",
        "np.random.SeedSequence((seed, b, 1))",
        ("tests/test_comm.py",),
    ),
    # ---------------------------------------------------------------- reward
    Mutant(
        "sqrt reward is a fourth root",
        "hydromj/agents/reward.py",
        "return 1.0 - np.sqrt(x)",
        "return 1.0 - x**0.25",
        (SRV,),
    ),
    Mutant(
        "piecewise knot 0.5 -> 0.4",
        "hydromj/agents/reward.py",
        "_PIECEWISE_R = np.array([1.0, 0.8, 0.5, 0.0])",
        "_PIECEWISE_R = np.array([1.0, 0.8, 0.4, 0.0])",
        (SRV,),
    ),
    Mutant(
        "penalty cap doubled",
        "hydromj/agents/reward.py",
        "penalty = np.minimum(gamma * np.abs(spread - count * corrections), cap)",
        "penalty = np.minimum(gamma * np.abs(spread - count * corrections), 2 * cap)",
        (SRV, "tests/test_comm.py"),
    ),
    # ---------------------------------------------------------------- safety
    Mutant(
        "rollback never saves a new snapshot",
        "hydromj/agents/safety.py",
        "self.team.keep_snapshot(self._good, good)",
        "pass",
        (SAFE,),
    ),
    Mutant(
        "reinit at 2 F_max",
        "hydromj/agents/safety.py",
        "return f > self.max_force",
        "return f > 2 * self.max_force",
        (SAFE,),
    ),
    Mutant(
        "rollback trigger at F_max",
        "hydromj/agents/safety.py",
        "return f >= self.trigger_force",
        "return f >= self.max_force",
        (SAFE,),
    ),
    Mutant(
        "save threshold doubled",
        "hydromj/agents/safety.py",
        "good = self._window_max < self.save_threshold",
        "good = self._window_max < 2 * self.save_threshold",
        (SAFE,),
    ),
    Mutant("window kept after a restore", "hydromj/agents/safety.py", "self._window_max[mask] = 0.0", "pass", (SAFE,)),
    # --------------------------------------------------------------- metrics
    Mutant("c1 from ram 2", "hydromj/metrics.py", 'out["c1"] = shares[:, 0]', 'out["c1"] = shares[:, 1]', (MET,)),
    Mutant(
        "correction sum of squares not weighted by samples",
        "hydromj/metrics.py",
        "correction_sumsq[b, r] += n * correction[b, r] * correction[b, r]",
        "correction_sumsq[b, r] += correction[b, r] * correction[b, r]",
        (MET,),
    ),
    Mutant(
        "peak from the minimum only",
        "hydromj/metrics.py",
        '"peak_abs_force_N": np.maximum(np.abs(self.force_min), np.abs(self.force_max)),',
        '"peak_abs_force_N": np.abs(self.force_min),',
        (MET,),
    ),
    Mutant(
        "mean over n + 1 samples",
        "hydromj/metrics.py",
        '"mean_force_N": self.force_sum / n,',
        '"mean_force_N": self.force_sum / (n + 1),',
        (MET,),
    ),
    Mutant(
        "p2p from |min|",
        "hydromj/metrics.py",
        '"p2p_force_N": self.force_max - self.force_min,',
        '"p2p_force_N": self.force_max + np.abs(self.force_min),',
        (MET,),
    ),
    # ------------------------------------------------------------ montecarlo
    Mutant(
        "every block starts at trial 0",
        "hydromj/montecarlo.py",
        'trial_offset=job["first"]',
        "trial_offset=0",
        (STUDY,),
    ),
    Mutant(
        "last block padded to the block size",
        "hydromj/montecarlo.py",
        "min(size, int(cfg.trials) - first)",
        "size",
        (STUDY,),
    ),
    Mutant(
        "reduction is after / before",
        "hydromj/montecarlo.py",
        'per_trial["rms_reduction_pct"] = (100.0 * (1.0 - after / base)).tolist()',
        'per_trial["rms_reduction_pct"] = (100.0 * (after / base)).tolist()',
        (STUDY,),
    ),
    Mutant(
        "an interrupt re-raised by a library is a traceback",
        "hydromj/montecarlo.py",
        "if _Interruption.requested:",
        "if False:",
        (STUDY,),
    ),
    Mutant(
        "block files named without their condition",
        "hydromj/montecarlo.py",
        'f"{cond.slug}__trials{block.first:05d}-',
        'f"trials{block.first:05d}-',
        (STUDY,),
    ),
    # ------------------------------------------------------------ checkpoint
    Mutant(
        "checkpoint hidden size not checked",
        "hydromj/checkpoint.py",
        "if shapes[key][1:] != shape:",
        "if False:",
        (LRUN,),
    ),
    # ------------------------------------------------------------- recording
    Mutant(
        "recorded actuator error without correction",
        "hydromj/recording.py",
        '"actuator_error_m": ref + dx - pos,',
        '"actuator_error_m": ref - pos,',
        (REC,),
    ),
    Mutant(
        "recorded tracking error sign",
        "hydromj/recording.py",
        '"tracking_error_m": ref - pos,',
        '"tracking_error_m": pos - ref,',
        (REC,),
    ),
    Mutant(
        "recorded estimate is sigma",
        "hydromj/recording.py",
        '"r_hat": "reward_estimate"',
        '"sigma_mm": "reward_estimate"',
        (REC,),
    ),
    Mutant(
        "recording grid restarts every period",
        "hydromj/recording.py",
        "if (self._step + i) % self.decimation == 0",
        "if i % self.decimation == 0",
        (REC,),
    ),
    # ------------------------------------------------------------- reference
    Mutant(
        "sine frequency in rad/s",
        "hydromj/reference.py",
        "wave = amplitude * np.sin(2.0 * np.pi * frequency_hz",
        "wave = amplitude * np.sin(np.pi * frequency_hz",
        (PROT, EXP),
    ),
    # ------------------------------------------------------------------ envs
    Mutant(
        "env observation: previous force is the current",
        "hydromj/agents/observation.py",
        "columns = [force[..., None], previous_force[..., None]]",
        "columns = [force[..., None], force[..., None]]",
        (ENVS,),
    ),
    Mutant(
        "gym reward from ram 1 only", "hydromj/envs/gym_env.py", "float(np.mean(reward))", "float(reward[0])", (ENVS,)
    ),
    Mutant(
        "env reset seed ignored by the channel",
        "hydromj/envs/core.py",
        "self.coordination = Coordination(cfg, self.n_rigs, self.n_rams",
        "self.coordination = Coordination(self.cfg, self.n_rigs, self.n_rams",
        (ENVS,),
    ),
    # ---------------------------------------------------------------- config
    Mutant(
        "control.kp read but ignored",
        "hydromj/config/adapters.py",
        "proportional_gain=float(cfg.control.kp))",
        "proportional_gain=250.0)",
        (CFG,),
    ),
    Mutant(
        "rig.rams overrides ignored",
        "hydromj/config/adapters.py",
        "dataclasses.replace(shared, **{k: _number(parameter_key(cfg, name, k), v) for k, v in values.items()})",
        "shared",
        (CFG, EXP),
    ),
    # ---------------------------------------------------------- every key, every class of value
    Mutant(
        "hidden layers unbounded",
        "hydromj/agents/settings.py",
        "if not 1 <= getattr(self, name) <= MAX_HIDDEN:",
        "if not 1 <= getattr(self, name):",
        ("tests/test_bad_input_property.py::test_every_key_with_every_class_of_value[train]",),
    ),
    Mutant(
        "phase order not checked",
        "hydromj/config/checks.py",
        'if not (order[:1] == ["baseline"] and sorted(order) == sorted(PHASES)):',
        "if False:",
        ("tests/test_bad_input_property.py::test_every_key_with_every_class_of_value[train]",),
    ),
    Mutant(
        "a message period shorter than the learning period accepted",
        "hydromj/config/checks.py",
        "if not (math.isfinite(ratio) and round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-6 * ratio):",
        "if not (math.isfinite(ratio) and abs(ratio - round(ratio)) <= 1e-6 * max(ratio, 1.0)):",
        ("tests/test_cli.py::test_cli_bad_input_one_line_error",),
    ),
    Mutant(
        "overdamped spool's fast pole ignored",
        "hydromj/hydraulics/parameters.py",
        '"spool": omega_v * (zeta + math.sqrt(zeta * zeta - 1.0)) if zeta > 1.0 else omega_v,',
        '"spool": omega_v,',
        ("tests/test_bad_input_property.py::test_every_key_with_every_class_of_value[train]",),
    ),
    Mutant(
        "position loop mode ignored",
        "hydromj/hydraulics/parameters.py",
        '"position loop": self.proportional_gain * self.spool_gain * flow_gain / self.annulus_area,',
        '"position loop": 0.0,',
        ("tests/test_bad_input_property.py::test_every_key_with_every_class_of_value[train]",),
    ),
    # ---------------------------------------------------------------- cylinders as a component
    Mutant(
        "static balance ignores gravity",
        "hydromj/hydraulics/cylinder.py",
        "need = data.qfrc_inverse - other - data.qfrc_applied",
        "need = -other - data.qfrc_applied",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "effective mass not inverted",
        "hydromj/hydraulics/cylinder.py",
        "out[idx] = 1.0 / float(j[0] @ x[0])",
        "out[idx] = float(j[0] @ x[0])",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "static balance without the transpose of the moment matrix",
        "hydromj/hydraulics/cylinder.py",
        "a = rows[:, dofs].T  # (n_dofs, N)",
        "a = rows[:, dofs]  # (n_dofs, N)",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "timestep check at twice the stable limit",
        "hydromj/hydraulics/cylinder.py",
        "if dt > limits[b, c]:",
        "if dt > 2 * limits[b, c]:",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "timestep not checked at reset",
        "hydromj/hydraulics/cylinder.py",
        "        if self.check_timestep:\n            self._check_timestep(data)\n        return force",
        "        return force",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "a changed timestep not checked in step",
        "hydromj/hydraulics/cylinder.py",
        "if self.check_timestep and timestep != self._checked_timestep:",
        "if self.check_timestep and timestep != timestep:",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "overtravel allowance ignored",
        "hydromj/hydraulics/kernel.py",
        "if not -overtravel <= y <= prm[servo.STROKE] + overtravel:",
        "if not -overtravel <= y <= prm[servo.STROKE] + 10.0 * overtravel:",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "rod chamber volume not checked",
        "hydromj/hydraulics/kernel.py",
        "if v1 <= 0.0 or v2 <= 0.0:",
        "if v1 <= 0.0:",
        ("tests/test_cylinder.py", H + "::test_chamber_volumes_are_the_cap_and_rod_sides_of_the_stroke"),
    ),
    Mutant(
        "probe coefficients ignored",
        "hydromj/hydraulics/kernel.py",
        "total += probe_coef[b, m, t] * actuator_force[probe_id[b, m, t]]",
        "total += actuator_force[probe_id[b, m, t]]",
        ("tests/test_chain.py",),
    ),
    Mutant(
        "stroke offset ignored",
        "hydromj/hydraulics/kernel.py",
        "y = actuator_length[a] - stroke_offset[b, c]",
        "y = actuator_length[a]",
        ("tests/test_cylinder.py",),
    ),
    Mutant(
        "balance pressures from the wrong sign of the force",
        "hydromj/hydraulics/cylinder.py",
        "p1 = (a2 * total + force) / (a1 + a2)",
        "p1 = (a2 * total - force) / (a1 + a2)",
        ("tests/test_cylinder.py",),
    ),
    # ---------------------------------------------------------------- N rams
    Mutant(
        "load cell of a spring's second node with the wrong sign",
        "hydromj/rig.py",
        "coef = dirs[j - 1] if i == j else -dirs[j]",
        "coef = dirs[j - 1] if i == j else dirs[j]",
        ("tests/test_chain.py",),
    ),
    Mutant(
        "spring tendon: second ram's coefficient sign",
        "hydromj/rig.py",
        'tendon.wrap_joint(f"ram{j + 1}_stroke", -float(dirs[j]))',
        'tendon.wrap_joint(f"ram{j + 1}_stroke", float(dirs[j]))',
        (RIG, "tests/test_chain.py"),
    ),
    Mutant(
        "allowable force not scaled by springs",
        "hydromj/rig.py",
        "return float(max_force) * np.asarray(self.cell_springs, dtype=np.float64)",
        "return np.full(len(self.cell_springs), float(max_force))",
        ("tests/test_chain.py",),
    ),
    Mutant(
        "N-ram penalty counts the others only",
        "hydromj/agents/reward.py",
        "count = 1 + has_message.sum(axis=2)",
        "count = has_message.sum(axis=2)",
        ("tests/test_comm.py",),
    ),
    Mutant(
        "ideal sharing without removing the mean",
        "hydromj/metrics.py",
        "ideal = tracking_error[k, b, r] - mean / n_errors",
        "ideal = tracking_error[k, b, r]",
        (MET, "tests/test_chain.py"),
    ),
    Mutant(
        "mean over the rams skips the last one",
        "hydromj/metrics.py",
        "for q in range(1, n_errors):",
        "for q in range(1, n_errors - 1):",
        (MET, "tests/test_chain.py"),
    ),
    Mutant(
        "first sample of a period left out of ram 1's sums",
        "hydromj/metrics.py",
        "total, sumsq, lo, hi = f0, f0 * f0, f0, f0",
        "total, sumsq, lo, hi = 0.0, 0.0, f0, f0",
        (MET,),
    ),
    Mutant(
        "a cell's peak from the tension side only",
        "hydromj/metrics.py",
        "max(cell_max_abs[b, r], max(hi, -lo))",
        "max(cell_max_abs[b, r], hi)",
        (MET, "tests/test_safety.py"),
    ),
    Mutant(
        "spring minimum not kept across periods",
        "hydromj/metrics.py",
        "spring_min[b, j] = min(spring_min[b, j], lo)",
        "spring_min[b, j] = lo",
        (MET, "tests/test_chain.py"),
    ),
    Mutant(
        "task error sums only the first sample",
        "hydromj/metrics.py",
        "sumsq += task_error[k, b, r] * task_error[k, b, r]",
        "sumsq = task_error[0, b, r] * task_error[0, b, r]",
        (MET, "tests/test_arms.py"),
    ),
    Mutant(
        "sharing band widened", "hydromj/metrics.py", "SHARING_BAND = (0.6, 1.4)", "SHARING_BAND = (0.5, 1.5)", (MET,)
    ),
    Mutant(
        "neighbour topology hears everyone",
        "hydromj/agents/comm.py",
        "return np.abs(i - j) == 1",
        "return i != j",
        ("tests/test_comm.py",),
    ),
    Mutant(
        "chain mountings all alike",
        "hydromj/rig.py",
        "return tuple(1 if i % 2 == 0 else -1 for i in range(n_rams))",
        "return tuple(1 for i in range(n_rams))",
        ("tests/test_chain.py",),
    ),
    # ---------------------------------------------------------------- arms
    Mutant(
        "arm IK elbow up (numpy)",
        "hydromj/arms.py",
        "elbow = -np.arccos(c2)",
        "elbow = np.arccos(c2)",
        ("tests/test_arms.py",),
    ),
    Mutant(
        "arm IK elbow up (compiled)",
        "hydromj/arms.py",
        "q1e = -np.arccos(c2)",
        "q1e = np.arccos(c2)",
        ("tests/test_arms.py",),
    ),
    Mutant(
        "arm 2 not mirrored",
        "hydromj/arms.py",
        "_SIDE = np.array([1.0, -1.0])",
        "_SIDE = np.array([1.0, 1.0])",
        ("tests/test_arms.py",),
    ),
    Mutant(
        "correction against the axis",
        "hydromj/arms.py",
        "targets = grasps[:, None, :, :] + correction[None, :, :, None] * axis[:, None, None, :]  # (n, B, 2, 2)\n"
        "        phi = np.asarray(plan, dtype=np.float64)[:, 2]\n        gripper = np.ascontiguousarray",
        "targets = grasps[:, None, :, :] - correction[None, :, :, None] * axis[:, None, None, :]  # (n, B, 2, 2)\n"
        "        phi = np.asarray(plan, dtype=np.float64)[:, 2]\n        gripper = np.ascontiguousarray",
        ("tests/test_arms.py",),
    ),
    Mutant(
        "grasps a whole gap from the centre",
        "hydromj/arms.py",
        "half_span = bar_half + 0.5 * float(spring.free_length)",
        "half_span = bar_half + float(spring.free_length)",
        ("tests/test_arms.py",),
    ),
    Mutant(
        "bar spring stiffness sign",
        "hydromj/arms.py",
        "biasprm[:3] = [k * float(spring.free_length), -k, 0.0]",
        "biasprm[:3] = [k * float(spring.free_length), k, 0.0]",
        ("tests/test_arms.py",),
    ),
    Mutant(
        "arm load cell reads compression positive",
        "hydromj/arms.py",
        'tension = ForceProbe("spring1", (("spring1_compression_bank", -1.0), ("spring1_tension_bank", -1.0)))',
        'tension = ForceProbe("spring1", (("spring1_compression_bank", 1.0), ("spring1_tension_bank", 1.0)))',
        ("tests/test_arms.py",),
    ),
    Mutant(
        "joint ranges not set from the strokes",
        "hydromj/arms.py",
        "spec.joint(prefix + joint).range = [float(ends[:, i].min()), float(ends[:, i].max())]",
        "pass",
        ("tests/test_arms.py",),
    ),
    Mutant(
        "forward kinematics drops the grasp offset",
        "hydromj/arms.py",
        "x = shoulder[0] + boom * np.cos(a1) + stick * np.cos(a2) + grasp * np.cos(a3)",
        "x = shoulder[0] + boom * np.cos(a1) + stick * np.cos(a2)",
        ("tests/test_arms.py",),
    ),
    # ---------------------------------------------------------------- whole
    # (Not listed: another noise block size is an equivalent mutant; the stream is the same.)
    Mutant(
        "paper-rig learning results drift (noise drawn transposed)",
        "hydromj/agents/srv.py",
        "rng.standard_normal((_NOISE_BLOCK, self.n_rams))",
        "rng.standard_normal((self.n_rams, _NOISE_BLOCK)).T",
        (REG,),
    ),
    # ---------------------------------------------------------- agents, vector env
    Mutant(
        "oracle keeps the common mode",
        "hydromj/agents/classical.py",
        "return error - error.mean(axis=1, keepdims=True)",
        "return error",
        (AGT,),
    ),
    Mutant(
        "admittance pushes the wrong way",
        "hydromj/agents/classical.py",
        "np.clip(-self.direction * self.gain",
        "np.clip(self.direction * self.gain",
        (AGT,),
    ),
    Mutant(
        "admittance filter gain dropped",
        "hydromj/agents/classical.py",
        "(1.0 - self.pole) * observation.force",
        "observation.force",
        (AGT,),
    ),
    Mutant(
        "sensitivity per two steps",
        "hydromj/agents/classical.py",
        "/ IDENTIFICATION_STEP_M\n",
        "/ (2 * IDENTIFICATION_STEP_M)\n",
        (AGT,),
    ),
    Mutant("autoreset repeats the seed", "hydromj/envs/vector_env.py", "            self._seed += 1\n", "", (VEC,)),
    Mutant(
        "shards all read the first rigs' references",
        "hydromj/simulator.py",
        "stroke_references[:, lo:hi],\n                encoder_resolution",
        "stroke_references[:, : hi - lo],\n                encoder_resolution",
        (VEC,),
    ),
    Mutant(
        "policy units ignored on the observation",
        "hydromj/agents/policy.py",
        "            obs = self.units.observation(obs)\n",
        "",
        (VEC,),
    ),
    Mutant(
        "vector env ignores the trial index of its rigs",
        "hydromj/envs/core.py",
        "self.coordination = Coordination(cfg, self.n_rigs, self.n_rams, max_force=self.episode.max_force)",
        "self.coordination = Coordination(cfg, 1, self.n_rams, max_force=self.episode.max_force)",
        (VEC,),
    ),
    # ---------------------------------------------------------- bad input owned by the physics
    Mutant(
        "spring stability limit without the 2 of semi-implicit Euler",
        "hydromj/rig.py",
        "if 2.0 / omega < limit:\n            limit, which = 2.0 / omega,",
        "if 1.0 / omega < limit:\n            limit, which = 1.0 / omega,",
        ("tests/test_rig.py",),
    ),
    Mutant(
        "negative frequencies accepted",
        "hydromj/reference.py",
        '        "frequency_hz": (0.0, False),\n',
        "",
        ("tests/test_cli.py",),
    ),
    # ---------------------------------------------------------- faults
    Mutant(
        "late messages overwrite newer ones",
        "hydromj/agents/comm.py",
        "newer = arriving & (seq > self.received_seq)",
        "newer = arriving",
        (FLT,),
    ),
    Mutant(
        "timeout one instant late",
        "hydromj/agents/comm.py",
        "self._now - self.received_seq <= self.timeout_instants",
        "self._now - self.received_seq <= self.timeout_instants + 1",
        (FLT,),
    ),
    Mutant(
        "silence blocks what the ram hears, not what it sends",
        "hydromj/faults/__init__.py",
        "blocked[hit, :, f.ram] = True",
        "blocked[hit, f.ram, :] = True",
        (FLT,),
    ),
    Mutant(
        "delay in instants off by one",
        "hydromj/faults/__init__.py",
        "late = np.rint((low + spread * draws) / self.period_s).astype(np.int64)",
        "late = np.rint((low + spread * draws) / self.period_s).astype(np.int64) + 1",
        (FLT,),
    ),
    Mutant(
        "null shift of the wrong sign",
        "hydromj/faults/__init__.py",
        'prm[hit, r, servo.U0] += f.settings["command_V"]',
        'prm[hit, r, servo.U0] -= f.settings["command_V"]',
        (FLT,),
    ),
    Mutant(
        "null shift ignored by the paper's valve",
        "hydromj/hydraulics/servo.py",
        "drive_gain * (u + u0),",
        "drive_gain * u,",
        (FLT,),
    ),
    Mutant(
        "blockage on the other cylinder",
        "hydromj/faults/__init__.py",
        'prm[hit, r, servo.CV] *= f.settings["flow_fraction"]',
        'prm[hit, 1 - r, servo.CV] *= f.settings["flow_fraction"]',
        (FLT,),
    ),
    Mutant(
        "stuck spool keeps its velocity",
        "hydromj/faults/__init__.py",
        "        if stopped.any():\n            sim.stop_spools(stopped)\n",
        "",
        (FLT,),
    ),
    Mutant(
        "drift twice as fast",
        "hydromj/faults/__init__.py",
        'offset = f.settings["rate_N_per_s"] * (times[rows] - f.start_s)',
        'offset = 2 * f.settings["rate_N_per_s"] * (times[rows] - f.start_s)',
        (FLT,),
    ),
    Mutant(
        "lost counts come back",
        "hydromj/faults/__init__.py",
        "min(max((t - f.start_s) / (f.end_s - f.start_s), 0.0), 1.0)",
        "(0.0 if t >= f.end_s else min(max((t - f.start_s) / (f.end_s - f.start_s), 0.0), 1.0))",
        (FLT,),
    ),
    Mutant(
        "metrics on the faulty reading",
        "hydromj/runner.py",
        "self.stats[phase.name].add(\n            cell,\n            correction,",
        "self.stats[phase.name].add(\n            force,\n            correction,",
        (FLT,),
    ),
    Mutant(
        "runaway test on the faulty reading",
        "hydromj/runner.py",
        "hit = (np.abs(cell) >= self.max_force).any(axis=2)",
        "hit = (np.abs(force) >= self.max_force).any(axis=2)",
        (FLT + "::test_a_runaway_is_judged_on_the_true_force_even_while_both_readings_read_zero",),
    ),
    Mutant(
        "non-finite ram not re-drawn",
        "hydromj/learning.py",
        "                self.agent.reinitialize(bad)\n",
        "                pass\n",
        (FLT,),
    ),
    Mutant(
        "fault hits every trial",
        "hydromj/faults/__init__.py",
        "        return np.isin(np.arange(trial_offset, trial_offset + n_trials), self.rigs)",
        "        return np.ones(n_trials, dtype=bool)",
        (FLT,),
    ),
    # ---------------------------------------------------------- deployment over UDP
    Mutant(
        "a message marked lost is taken",
        "hydromj/deploy/learner.py",
        "        if packet.flags & LOST:\n            return\n",
        "",
        (DEP + "::test_lockstep_loss_is_never_taken_and_delay_arrives_on_its_instant",),
    ),
    Mutant(
        "lock-step delay ignored",
        "hydromj/deploy/learner.py",
        "deliver = instant + round(late / self.period_s) if",
        "deliver = instant if",
        (DEP + "::test_lockstep_loss_is_never_taken_and_delay_arrives_on_its_instant",),
    ),
    Mutant(
        "a learner sends ram 1's error",
        "hydromj/deploy/learner.py",
        "self._send(instant, np.ascontiguousarray(actuator_errors_mm[:, self.ram]))",
        "self._send(instant, np.ascontiguousarray(actuator_errors_mm[:, 0]))",
        (DEP + "::test_lockstep_metrics_equal_the_in_process_run",),
    ),
    Mutant(
        "a lost learner's ram keeps its last correction",
        "hydromj/deploy/physics.py",
        "        self.dx[:, r] = 0.0  # held on P control from now on\n",
        "",
        (DEP + "::test_killing_a_learner_holds_its_ram_and_the_run_finishes",),
    ),
    Mutant(
        "learners read F(t) as F(t - dt)",
        "hydromj/deploy/learner.py",
        "force=columns[0],\n                previous_force=columns[1],",
        "force=columns[0],\n                previous_force=columns[0],",
        (DEP + "::test_lockstep_metrics_equal_the_in_process_run",),
    ),
    Mutant(
        "encoder fault on the wrong cylinder count",
        "hydromj/faults/__init__.py",
        "            offset[hit, f.ram] += value",
        "            offset[hit, 0] += value",
        (FLT,),
    ),
    # ------------------------------------------------- a fair comparison
    Mutant(
        "policy interface clips at one unit again",
        "hydromj/agents/observation.py",
        "return self.action_unit_m * np.clip(np.asarray(action, dtype=np.float64), -bound, bound)",
        "return self.action_unit_m * np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)",
        ("tests/test_compare.py::test_the_policies_interface_does_not_limit_the_comparators",),
    ),
    Mutant(
        "IPPO advantages normalised over every ram together",
        "hydromj/compare/ippo.py",
        "adv = (adv - adv.mean(dim=1, keepdim=True)) / (adv.std(dim=1, keepdim=True) + 1e-8)",
        "adv = (adv - adv.mean()) / (adv.std() + 1e-8)",
        ("tests/test_vector_env.py::test_each_ipp_learner_learns_only_from_its_own_ram",),
    ),
    Mutant(
        "IPPO gradient norm clipped over every ram together",
        "hydromj/compare/ippo.py",
        "norms = torch.sqrt(torch.stack([(g.reshape(self.n, -1) ** 2).sum(dim=1) for g in grads]).sum(dim=0))",
        "norms = torch.sqrt(torch.stack([(g.reshape(self.n, -1) ** 2).sum() for g in grads]).sum()).expand(self.n)",
        ("tests/test_vector_env.py::test_each_ipp_learner_learns_only_from_its_own_ram",),
    ),
    Mutant(
        "frozen IPPO actor i reads ram 0's observation",
        "hydromj/agents/ippo.py",
        "means = [actor.mean(scaled[:, i]) for i, actor in enumerate(self.actors)]",
        "means = [actor.mean(scaled[:, 0]) for i, actor in enumerate(self.actors)]",
        ("tests/test_vector_env.py::test_ippo_actors_act_on_the_native_loop_as_on_the_pettingzoo_env",),
    ),
    Mutant(
        "deep-RL evaluation trials repeat across policy seeds",
        "hydromj/compare/app.py",
        'policy=[i["checkpoints"][-1][1] for i in infos],',
        'policy=[infos[0]["checkpoints"][-1][1]] * len(infos),',
        ("tests/test_compare.py::test_deep_rl_rows_use_distinct_trials_per_policy_seed",),
    ),
    Mutant(
        "batched deep-RL evaluation: the first policy acts on every block",
        "hydromj/compare/evaluation.py",
        "return np.concatenate([agent.act(block(rows), explore=explore) for agent, rows in self._blocks()])",
        "return np.concatenate([self.agents[0].act(block(rows), explore=explore) for _, rows in self._blocks()])",
        ("tests/test_compare.py::test_deep_rl_rows_use_distinct_trials_per_policy_seed",),
    ),
    Mutant(
        "deep-RL row interval resamples trials, not training seeds",
        "hydromj/compare/report.py",
        "ci_low, ci_high = median_interval(rms, blocks=max(1, policy_seeds))",
        "ci_low, ci_high = median_interval(rms)",
        ("tests/test_compare.py::test_the_interval_of_a_deep_rl_row_resamples_training_seeds",),
    ),
    Mutant(
        "deep-RL aggregate counts every trial as a run",
        "hydromj/compare/report.py",
        "return scores.reshape(seeds, -1).mean(axis=1) if seeds > 1 else scores",
        "return scores",
        ("tests/test_compare.py::test_a_deep_rl_aggregate_counts_training_seeds_as_its_runs",),
    ),
    Mutant(
        "SAC back to one gradient step per vector step",
        "hydromj/compare/training.py",
        '"SAC": {"train_freq": 1, "gradient_steps": -1},',
        '"SAC": {"train_freq": 1, "gradient_steps": 1},',
        ("tests/test_compare.py::test_sac_takes_one_gradient_step_per_transition",),
    ),
    Mutant(
        "interquartile mean of every score",
        "hydromj/compare/report.py",
        "return float(ordered[cut : ordered.size - cut].mean())",
        "return float(ordered.mean())",
        ("tests/test_compare.py::test_the_aggregate_is_the_interquartile_mean_with_a_stratified_interval",),
    ),
    # ------------------------------------------------- a deployment only listens to its peers
    Mutant(
        "deploy: a datagram from an unpinned address admitted",
        "hydromj/deploy/wire.py",
        "if (pinned is None and not e.introduces) or (pinned is not None and pinned != address):",
        "if pinned is None and not e.introduces:",
        (
            DEP + "::test_the_gate_admits_only_its_peers_expected_datagrams",
            DEP + "::test_strangers_datagrams_are_dropped_counted_and_change_nothing",
        ),
    ),
    Mutant(
        "deploy: hello admitted without the run's token",
        "hydromj/deploy/wire.py",
        "if not (isinstance(token, str) and hmac.compare_digest(token.encode(), self.token.encode())):",
        "if not isinstance(token, str):",
        (DEP + "::test_the_gate_admits_only_its_peers_expected_datagrams",),
    ),
    Mutant(
        "deploy: HMAC tag not compared",
        "hydromj/deploy/wire.py",
        "if len(mac) < TAG_BYTES or not hmac.compare_digest(mac, tag(key, data)):",
        "if len(mac) < TAG_BYTES:",
        (
            DEP + "::test_tags_round_trip_and_a_flipped_bit_or_a_missing_tag_fails",
            DEP + "::test_the_gate_admits_only_its_peers_expected_datagrams",
        ),
    ),
    Mutant(
        "deploy: correction bound not applied",
        "hydromj/deploy/physics.py",
        "valid = np.abs(v[:b]) <= self.max_correction_m  # False for NaN",
        "valid = np.isfinite(v[:b])",
        (
            DEP + "::test_corrections_beyond_the_bound_or_non_finite_are_refused",
            DEP + "::test_realtime_reports_round_trips_late_corrections_and_the_bound",
        ),
    ),
    Mutant(
        "deploy: a rejected datagram not counted",
        "hydromj/deploy/wire.py",
        "            self.rejected += 1\n",
        "",
        (
            DEP + "::test_the_gate_admits_only_its_peers_expected_datagrams",
            DEP + "::test_strangers_datagrams_are_dropped_counted_and_change_nothing",
        ),
    ),
    Mutant(
        "deploy: replayed sequence numbers admitted",
        "hydromj/deploy/wire.py",
        "if p.seq <= last or (self.ceiling is not None and p.seq > self.ceiling):",
        "if self.ceiling is not None and p.seq > self.ceiling:",
        (DEP + "::test_the_gate_admits_only_its_peers_expected_datagrams",),
    ),
    Mutant(
        "deploy: datagram size not checked",
        "hydromj/deploy/wire.py",
        "elif p.values is None or p.values.size != e.values:",
        "elif p.values is None:",
        (DEP + "::test_the_gate_admits_only_its_peers_expected_datagrams",),
    ),
    # ------------------------------------------------- real time
    Mutant(
        "deploy: late corrections not counted",
        "hydromj/deploy/physics.py",
        "                self.late_acts += 1\n",
        "                pass\n",
        (DEP + "::test_realtime_reports_round_trips_late_corrections_and_the_bound",),
    ),
    Mutant(
        "deploy: clock offset read at the ping, not the round trip's middle",
        "hydromj/deploy/learner.py",
        "sample = (t1 - t0, packet.deliver - 0.5 * (t0 + t1))",
        "sample = (t1 - t0, packet.deliver - t0)",
        (DEP + "::test_the_clock_offset_is_within_half_the_round_trip_of_the_truth",),
    ),
    Mutant(
        "recording: a period's cylinder states stamped at its end, not its last sample",
        "hydromj/recording.py",
        "t = float(record.t[-1])  # the states are those of the period's last sample",
        "t = float(record.t[-1]) + self.timestep",
        (IDT + "::test_a_replay_with_the_recorded_parameters_gives_the_recording_back",),
    ),
    Mutant(
        "identify: pressures compared one control period late",
        "hydromj/identify/recording.py",
        "np.rint(period_end).astype(np.int64) - 1",
        "np.rint(period_end).astype(np.int64)",
        (IDT + "::test_a_replay_with_the_recorded_parameters_gives_the_recording_back",),
    ),
    Mutant(
        "identify: the correction held over a period read at its end",
        "hydromj/identify/replay.py",
        "starts + 0.5 * self.dt, side=",
        "starts + self.period_s, side=",
        (IDT + "::test_a_replay_with_the_recorded_parameters_gives_the_recording_back",),
    ),
    Mutant(
        "identify: recorded samples matched to the next physics step",
        "hydromj/identify/replay.py",
        "self.sample_step = np.rint(recording.t / self.dt).astype(np.int64)",
        "self.sample_step = np.rint(recording.t / self.dt).astype(np.int64) + 1",
        (IDT + "::test_a_replay_with_the_recorded_parameters_gives_the_recording_back",),
    ),
    Mutant(
        "cylinders: per-rig parameters kept but not packed for the kernel",
        "hydromj/hydraulics/cylinder.py",
        "        self.params[:] = np.stack([np.stack([p.packed() for p in rig]) for rig in rows])\n",
        "",
        (IDT + "::test_each_rig_of_a_batch_runs_its_own_cylinders_as_a_separate_run_would",),
    ),
    Mutant(
        "cylinders: every rig's sub-steps from rig 0's parameters",
        "hydromj/hydraulics/cylinder.py",
        "                substeps = rig[c].hydraulic_substeps(timestep)",
        "                substeps = self.rig_parameters[0][c].hydraulic_substeps(timestep)",
        (IDT + "::test_each_rig_of_a_batch_runs_its_own_cylinders_as_a_separate_run_would",),
    ),
    Mutant(
        "sensors: every signal filtered with the first pole",
        "hydromj/sensors.py",
        "state[b, 0] = e[b] * y1 + g1[b] * u",
        "state[b, 0] = e[0] * y1 + g1[0] * u",
        (IDT + "::test_per_rig_load_cell_poles_equal_separate_filters",),
    ),
    Mutant(
        "runner: candidate load-cell poles laid out ram-major",
        "hydromj/runner.py",
        "LoadCellFilter(np.repeat(poles, self.n_rams)",
        "LoadCellFilter(np.tile(poles, self.n_rams)",
        (IDT + "::test_recovery_of_drawn_hidden_values_and_the_flow_gain_flagged",),
    ),
    Mutant(
        "identify: the Jacobian's central difference upside down",
        "hydromj/identify/fit.py",
        "jac = (r[1 : 1 + n_params] - r[1 + n_params :]).T / (plus - minus)",
        "jac = (r[1 + n_params :] - r[1 : 1 + n_params]).T / (plus - minus)",
        (IDT + "::test_recovery_of_drawn_hidden_values_and_the_flow_gain_flagged",),
    ),
    Mutant(
        "identify: the eigen-directions not checked by simulation",
        "hydromj/identify/fit.py",
        "    if finite:\n",
        "    if False:\n",
        (IDT + "::test_recovery_of_drawn_hidden_values_and_the_flow_gain_flagged",),
    ),
    Mutant(
        "identify: residual autocorrelation left out of the covariance",
        "hydromj/identify/fit.py",
        "        meat += q * tau * (j.T @ j)",
        "        meat += q * (j.T @ j)",
        (
            IDT + "::test_the_autocorrelation_time_of_white_and_ar1_residuals",
            IDT + "::test_recovery_of_drawn_hidden_values_and_the_flow_gain_flagged",
        ),
    ),
    Mutant(
        "identify: a cylinder's fitted key replaces its other overrides",
        "hydromj/identify/parameters.py",
        "entries[p.cylinder] = {**(entries.get(p.cylinder) or {}), p.field: v}",
        "entries[p.cylinder] = {p.field: v}",
        (IDT + "::test_recovery_of_drawn_hidden_values_and_the_flow_gain_flagged",),
    ),
    Mutant(
        "identify: the bounds' corners not checked",
        "hydromj/identify/run.py",
        "corners = list(itertools.product(*[(p.lower, p.upper) for p in free]))",
        "corners = list(itertools.product(*[(p.start,) for p in free]))",
        (IDT + "::test_bad_input_exits_2_with_one_line_naming_the_key",),
    ),
    Mutant(
        "reference: the chirp's frequency rises twice as fast",
        "hydromj/reference.py",
        "0.5 * (f1 - f0) / duration * inside**2",
        "(f1 - f0) / duration * inside**2",
        (IDT + "::test_the_chirp_sweeps_linearly_from_its_start_to_its_end_frequency",),
    ),
    Mutant(
        "cli: an @FILE's values dropped",
        "hydromj/cli.py",
        '            out.append(f"{key}={text}")',
        "            pass",
        (IDT + "::test_the_command_fits_writes_and_a_later_run_loads_the_result",),
    ),
    Mutant(
        "runaway watch skipped below twice the allowable force",
        "hydromj/runner.py",
        "np.abs(cell).max() >= self._least_max_force",
        "np.abs(cell).max() >= 2.0 * self._least_max_force",
        (PROT + "::test_runaway_is_flagged_at_the_first_sample_past_fmax",),
    ),
    # ------------------------------------------------- speed: the batch built in decimal blocks
    Mutant(
        "batched kinematics: rigs tiled ram by ram (base and direction interleaved wrongly)",
        "hydromj/rig.py",
        "return np.repeat(np.asarray(values, dtype=np.float64)[..., None, :], n_rigs, axis=-2)",
        "return np.repeat(np.asarray(values, dtype=np.float64), n_rigs, axis=-1).reshape("
        "np.shape(values)[:-1] + (n_rigs, np.shape(values)[-1]))",
        (RIG + "::test_batched_kinematics_are_the_per_ram_formulas_element_by_element",),
    ),
    Mutant(
        "safety rule: a restore copies every ram's saved weights back",
        "hydromj/agents/srv.py",
        "np.copyto(destination, source, where=mask.reshape(mask.shape + (1,) * (destination.ndim - 2)))",
        "np.copyto(destination, source)",
        (SAFE,),
    ),
    Mutant(
        "safety rule: keeping a snapshot overwrites the weights instead",
        "hydromj/agents/srv.py",
        "_copy_rams(saved[k].detach().numpy(), weights, mask)",
        "_copy_rams(weights, saved[k].detach().numpy(), mask)",
        (SAFE,),
    ),
    Mutant(
        "masked rams' control nets still learn",
        "hydromj/agents/srv.py",
        "            srv_error *= keep\n",
        "",
        (SRV, SAFE),
    ),
    Mutant(
        "batch: each copy placed one rig further",
        "hydromj/rig.py",
        ".pos = [0.0, RIG_SPACING_M * b, 0.0]",
        ".pos = [0.0, RIG_SPACING_M * (b + 1), 0.0]",
        (RIG + "::test_the_block_built_batch_is_bit_identical_to_b_attaches",),
    ),
    Mutant(
        "batch: a block of rigs 0-99 named with leading zeros",
        "hydromj/rig.py",
        " and (start > 0 or k == 0):",
        ":",
        (RIG + "::test_the_block_built_batch_is_bit_identical_to_b_attaches",),
    ),
    Mutant(
        "batch: qpos addresses of the last rig given to rig 0",
        "hydromj/rig.py",
        "per_rig[int(head[3:])]",
        "per_rig[int(head[3:]) % max(1, n_rigs - 1)]",
        (RIG + "::test_a_thousand_rig_batch_builds_in_one_pass_per_power_of_ten",),
    ),
    Mutant(
        "batched step: the last column's state left behind",
        "hydromj/hydraulics/kernel.py",
        "            for j in range(n_paper):\n                for i in range(servo.N_STATE):\n"
        "                    states[",
        "            for j in range(n_paper - 1):\n                for i in range(servo.N_STATE):\n"
        "                    states[",
        (RIG + "::test_batch_of_100_steps_one_second_without_warnings",),
    ),
    # ---- issue 35: the second-order coupling
    Mutant(
        "chambers at the end-of-step stroke",
        "hydromj/hydraulics/kernel.py",
        "y_mid = 0.5 * (y_then + y)",
        "y_mid = y",
        (CPL,),
    ),
    Mutant(
        "continuous P loop at the step's end",
        "hydromj/hydraulics/kernel.py",
        "reference = 0.5 * (previous[b, c, 1] + stroke_references[k, b, c])",
        "reference = stroke_references[k, b, c]",
        (CPL,),
    ),
    Mutant(
        "joint damping left backward Euler",
        "hydromj/hydraulics/cylinder.py",
        "return np.flatnonzero(self.model.dof_damping > 0.0)",
        "return _NO_DOFS",
        (CPL, f"{PEER}::test_explicit_damping_is_worse_than_the_trapezoid"),
    ),
    Mutant(
        "digital P loop samples before the fluid catches up",
        "hydromj/hydraulics/kernel.py",
        "                    u = held_command[b, c]  # a sampled P loop: what it held over the step",
        "                    u = servo.quantise(servo.servo_command(stroke_references[k, b, c], "
        "_encoder_reading(y, encoder_offset[b, c], encoder_resolution), prm), prm[servo.DAC])",
        (CPL,),
    ),
    # ---- issue 35: identification uncertainty
    Mutant(
        "identify: a diverged candidate gets zero residuals (the best loss)",
        "hydromj/identify/fit.py",
        "r[prediction.diverged] = 1e3",
        "r[prediction.diverged] = 0.0",
        (IDT + "::test_a_candidate_that_diverged_explains_nothing",),
    ),
    Mutant(
        "identify: the refinement starts from the configured values, not the screen's best point",
        "hydromj/identify/fit.py",
        "refine(evaluate, z0, low, high, step=step",
        "refine(evaluate, z_start, low, high, step=step",
        (IDT + "::test_the_refinement_starts_from_the_screens_best_point",),
    ),
    Mutant(
        "identify: a direction judged not seen at alpha instead of 3 alpha",
        "hydromj/identify/fit.py",
        "seen = rise[k, 1] > BLIND_RISE * target",
        "seen = rise[k, 0] > BLIND_RISE * target",
        (IDT + "::test_a_direction_flat_near_the_fit_but_rising_farther_out_is_seen_and_widened",),
    ),
    Mutant(
        "identify: the step's bias taken as the move to half the step (not twice it)",
        "hydromj/identify/fit.py",
        "STEP_BIAS_FACTOR = 2.0",
        "STEP_BIAS_FACTOR = 1.0",
        (IDT + "::test_the_step_share_of_a_first_order_scheme_is_twice_its_move_at_half_the_step",),
    ),
    Mutant(
        "identify: the step's share left out of the sd",
        "hydromj/identify/step_share.py",
        "total = np.sqrt(noise**2 + (STEP_BIAS_FACTOR * shift) ** 2)",
        "total = noise.copy()",
        (IDT + "::test_the_step_share_widens_every_sd_and_flags_what_moves_beyond_the_noise",),
    ),
    Mutant(
        "identify: step-sensitive without the 1 % floor",
        "hydromj/identify/step_share.py",
        " and moved > STEP_SENSITIVE_FLOOR:",
        ":",
        (IDT + "::test_the_step_share_widens_every_sd_and_flags_what_moves_beyond_the_noise",),
    ),
    Mutant(
        "identify: step-sensitive past 1 noise sd instead of 2",
        "hydromj/identify/step_share.py",
        "if moved > STEP_SENSITIVE_SDS * noise[i]",
        "if moved > noise[i]",
        (IDT + "::test_the_step_share_widens_every_sd_and_flags_what_moves_beyond_the_noise",),
    ),
    Mutant(
        "identify: the half-step refit run at the full step",
        "hydromj/identify/run.py",
        'half["sim"]["dt"] = 0.5 * float(cfg.sim.dt)',
        'half["sim"]["dt"] = float(cfg.sim.dt)',
        (IDT + "::test_a_recording_at_a_finer_step_gives_no_confidently_wrong_spool",),
    ),
    Mutant(
        "identify: identified.yaml without the step it was fitted under",
        "hydromj/identify/app.py",
        "report.identified_yaml(found.result, cli.fitted_under(cfg))",
        "report.identified_yaml(found.result)",
        (IDT + "::test_the_command_fits_writes_and_a_later_run_loads_the_result",),
    ),
    Mutant(
        "cli: an @FILE fitted at another step warned only when the run's step is shorter",
        "hydromj/cli.py",
        "and not math.isclose(then[k], now[k])]",
        "and then[k] > now[k]]",
        (IDT + "::test_identified_yaml_names_the_step_it_was_fitted_under_and_another_step_warns_in_one_line",),
    ),
    Mutant(
        "cli: the step warnings read from the expanded overrides (no @FILE left)",
        "hydromj/cli.py",
        "for line in step_warnings(args, run.cfg):",
        "for line in step_warnings(expand_files(args), run.cfg):",
        (IDT + "::test_the_command_fits_writes_and_a_later_run_loads_the_result",),
    ),
    # ---- issue 35: recordings and bounds
    *[
        Mutant(
            name,
            "hydromj/identify/recording.py",
            old,
            new,
            (IDT + f"::test_a_bad_recording_exits_2_with_one_line_naming_its_line_or_column[{case}]",),
        )
        for name, case, old, new in (
            (
                "identify: non-finite rows dropped without a word",
                "nan rows",
                "        if not drop_nonfinite_rows:",
                "        if False:",
            ),
            (
                "identify: a reference faster than its sample rate accepted",
                "aliased",
                "    if rate < RATE_FACTOR * bandwidth[k]:",
                "    if rate < bandwidth[k]:",
            ),
            (
                "identify: time stamps in milliseconds accepted",
                "milliseconds",
                "    if interval > MAX_INTERVAL_S * (1 + 1e-9):",
                "    if interval > 1e9:",
            ),
            (
                "identify: a recording not starting at t = 0 accepted",
                "epoch",
                "    if abs(origin) > ORIGIN_TOLERANCE_S:",
                "    if False:",
            ),
            (
                "identify: a start away from the reference accepted",
                "not at rest",
                "        if abs(off) > tolerance:",
                "        if False:",
            ),
            (
                "identify: a start already moving accepted",
                "moving start",
                "        if moved > planned + tolerance:",
                "        if moved > planned + 1.0:",
            ),
            (
                "identify: a ragged row not caught",
                "ragged",
                "            if len(row) != width:",
                "            if False:",
            ),
            ("identify: a header-only file not caught", "header only", "    if not values:", "    if False:"),
            (
                "identify: a row with some ram cells empty accepted",
                "partial row",
                "        if partial.size:",
                "        if False:",
            ),
            (
                "identify: pressures between periods' ends dropped without a word",
                "pressures between periods",
                "    if not drop_off_period_pressures:",
                "    if False:",
            ),
            (
                "identify: messages count data rows, not the file's lines",
                "partial row",
                "            lines.append(reader.line_num)",
                "            lines.append(len(values))",
            ),
        )
    ],
    Mutant(
        "identify: identify.drop_nonfinite_rows drops only the first bad row",
        "hydromj/identify/recording.py",
        "        dropped[bad_rows] = True",
        "        dropped[bad_rows[:1]] = True",
        (IDT + "::test_explicit_keys_accept_what_they_name_with_a_note",),
    ),
    Mutant(
        "identify: identify.shift_time_origin shifts the pressures only",
        "hydromj/identify/recording.py",
        "            t=rec.t - origin,",
        "            t=rec.t,",
        (IDT + "::test_explicit_keys_accept_what_they_name_with_a_note",),
    ),
    Mutant(
        "identify: the report counts the samples left after a drop as recorded",
        "hydromj/identify/run.py",
        '"recorded": logged[name],',
        '"recorded": int(recording.signal(name)[0].size),',
        (IDT + "::test_the_report_counts_the_samples_of_each_signal_it_compared",),
    ),
    Mutant(
        "identify: a value tied to a parameter at its bound still identified",
        "hydromj/identify/fit.py",
        "and at_bounds[j] and abs(correlation[i, j]) > CORRELATED]",
        "and False]",
        (IDT + "::test_a_value_tied_to_a_parameter_at_its_bound_is_not_identified",),
    ),
    Mutant(
        "identify: identify.fit_window_s read but the whole fit part replayed",
        "hydromj/identify/run.py",
        "        split = window\n",
        "",
        (IDT + "::test_a_long_recording_is_fitted_on_its_first_window_and_validated_on_the_rest",),
    ),
    Mutant(
        "identify: default bounds not narrowed to the stable step",
        "hydromj/identify/run.py",
        "    if any(p.default_bounds for p in candidates.free):",
        "    if False:",
        (IDT + "::test_default_bounds_are_narrowed_to_the_stable_step_and_explicit_ones_refused_naming_sim_dt",),
    ),
    Mutant(
        "identify: default bounds narrowed on both sides alike",
        "hydromj/identify/parameters.py",
        "            kept[(i, side)] = widest(alone)",
        "            kept[(i, side)] = 1.0",
        (IDT + "::test_default_bounds_are_narrowed_to_the_stable_step_and_explicit_ones_refused_naming_sim_dt",),
    ),
    Mutant(
        "identify: explicit bounds past the stable step refused with the component's hint, not sim.dt",
        "hydromj/identify/run.py",
        "    if limits[worst] < dt:",
        "    if False:",
        (IDT + "::test_default_bounds_are_narrowed_to_the_stable_step_and_explicit_ones_refused_naming_sim_dt",),
    ),
    Mutant(
        "identify: at a bound only within 0.1 % of the range",
        "hydromj/identify/fit.py",
        "AT_BOUND = 0.01",
        "AT_BOUND = 1e-3",
        (IDT + "::test_at_a_bound_is_judged_relative_to_the_bounds_range",),
    ),
    Mutant(
        "identify: the replay keeps every physics step's load cells",
        "hydromj/identify/replay.py",
        "        self.force = np.empty((n_rigs, steps.size, n_rams))",
        "        self.force = np.empty((n_rigs, n_periods * n_sub, n_rams))",
        (IDT + "::test_a_long_recordings_replay_keeps_only_the_samples_it_compares",),
    ),
    # ---- issue 35: survivors of the suite
    Mutant(
        "survivor: a NaN force passes the divergence check",
        "hydromj/hydraulics/kernel.py",
        "if not abs(force) < DIVERGED_FORCE_N:",
        "if abs(force) >= DIVERGED_FORCE_N:",
        ("tests/test_cylinder.py::test_a_nan_state_stops_the_step_before_mujoco_gets_its_force",),
    ),
    Mutant(
        "survivor: use_parameters takes another viscous friction",
        "hydromj/hydraulics/cylinder.py",
        'for fixed in ("viscous_friction", "control_period"):',
        'for fixed in ("control_period",):',
        ("tests/test_cylinder.py::test_use_parameters_refuses_what_the_model_was_built_with",),
    ),
    Mutant(
        "survivor: a tendon cylinder's viscous seal friction dropped",
        "hydromj/hydraulics/cylinder.py",
        "model.tendon_damping[index] += gear * gear * prm.viscous_friction",
        "model.tendon_damping[index] += 0.0",
        ("tests/test_cylinder.py::test_seal_friction_on_a_tendon_is_coulomb_plus_viscous",),
    ),
    Mutant(
        "survivor: sim.dt up to the springs' bare limit",
        "hydromj/config/checks.py",
        "if cfg.sim.dt > 0.5 * spring_limit:",
        "if cfg.sim.dt > spring_limit:",
        (RIG + "::test_sim_dt_is_refused_past_half_the_springs_stable_limit",),
    ),
    Mutant(
        "survivor: supply_dip lowers only the named cylinder",
        "hydromj/faults/__init__.py",
        'prm[hit, :, servo.PS] *= f.settings["pressure_fraction"]',
        'prm[hit, r, servo.PS] *= f.settings["pressure_fraction"]',
        (FLT + "::test_a_supply_dip_slows_the_rig_and_ends",),
    ),
    Mutant(
        "survivor: the run key from the user's key alone",
        "hydromj/deploy/wire.py",
        "return hmac.new(key.encode(), token.encode(), hashlib.sha256).digest() if key else None",
        "return hashlib.sha256(key.encode()).digest() if key else None",
        (DEP + "::test_another_runs_datagrams_fail_under_the_same_user_key",),
    ),
    Mutant(
        "survivor: the learner's clock offset applied with the wrong sign",
        "hydromj/deploy/learner.py",
        "return clock() + offset_s",
        "return clock() - offset_s",
        (DEP + "::test_the_learner_reads_the_physics_clock_within_half_the_round_trip",),
    ),
    Mutant(
        "survivor: policy units reloaded without their action limit",
        "hydromj/agents/observation.py",
        'return cls(np.asarray(data["observation_unit"]), data["action_unit_m"], data.get("action_limit_m"))',
        'return cls(np.asarray(data["observation_unit"]), data["action_unit_m"])',
        ("tests/test_compare.py::test_a_policys_units_reload_with_their_action_limit",),
    ),
    Mutant(
        "survivor: SAC's updates multiplied by the envs",
        "hydromj/compare/training.py",
        "// model.batch_size if on_policy else 1)",
        "// model.batch_size if on_policy else RL_ENVS)",
        ("tests/test_compare.py::test_sac_takes_one_gradient_step_per_transition",),
    ),
    Mutant(
        "survivor: every IPPO learner trained on ram 1's reward",
        "hydromj/compare/ippo.py",
        "reward = torch.tensor([rewards[a] for a in agents], dtype=torch.float64)",
        "reward = torch.tensor([rewards[agents[0]] for a in agents], dtype=torch.float64)",
        (VEC + "::test_each_ippo_learner_is_trained_on_its_own_rams_reward",),
    ),
    Mutant(
        "survivor: the stratified bootstrap draws the same runs for every case",
        "hydromj/compare/report.py",
        "pick = rng.integers(0, runs, size=(runs, cases))",
        "pick = np.repeat(rng.integers(0, runs, size=(runs, 1)), cases, axis=1)",
        ("tests/test_compare.py::test_the_stratified_bootstrap_resamples_each_case_on_its_own",),
    ),
    Mutant(
        "survivor: a diverging simulation exits 2",
        "hydromj/cli.py",
        'print(f"error: simulation diverged: {exc}", file=sys.stderr)\n        return EXIT_FAILED',
        'print(f"error: simulation diverged: {exc}", file=sys.stderr)\n        return EXIT_BAD_INPUT',
        ("tests/test_cli.py::test_a_diverging_simulation_exits_1_not_2",),
    ),
    Mutant(
        "survivor: -h not taken as --help",
        "hydromj/cli.py",
        'if any(a in ("-h", "--help") for a in args):',
        'if any(a in ("--help",) for a in args):',
        ("tests/test_cli.py::test_dash_h_is_help",),
    ),
    # ------------------------------------------------- agents: what an agent is lives on its spec
    Mutant(
        "agents: a weight fault accepted for an agent that does not learn online",
        "hydromj/config/checks.py",
        "learning_agent=spec.learns_online and bool(cfg.learn.enabled),",
        "learning_agent=bool(cfg.learn.enabled),",
        (SPEC + "::test_the_checks_read_capabilities_not_names",),
    ),
    Mutant(
        "agents: init_from accepted for an agent with nothing to load",
        "hydromj/config/checks.py",
        "elif cfg.init_from is not None and not spec.loads_checkpoint:",
        "elif False:",
        (SPEC + "::test_the_checks_read_capabilities_not_names",),
    ),
    Mutant(
        "agents: a saved policy required only of the agents that need torch",
        "hydromj/config/checks.py",
        "    if spec.policy_suffix is not None:\n",
        "    if spec.needs_torch and spec.policy_suffix is not None:\n",
        (SPEC + "::test_the_checks_read_capabilities_not_names",),
    ),
    Mutant(
        "agents: deploy judged by the agent's name again",
        "hydromj/deploy/physics.py",
        "if not cfg.learn.enabled or not get_spec(str(cfg.agent)).deployable:",
        'if not cfg.learn.enabled or cfg.agent != "srv":',
        (SPEC,),
    ),
    Mutant(
        "agents: an entry point's spec read but not registered",
        "hydromj/agents/spec.py",
        "        _REGISTRY.setdefault(spec.name, spec)  # a built-in name keeps its built-in agent",
        "        pass",
        (SPEC + "::test_a_distributions_agent_works_in_train_study_compare_and_deploy",),
    ),
    Mutant(
        "agents: an entry point's object not checked to be a spec",
        "hydromj/agents/spec.py",
        "        if not isinstance(spec, AgentSpec):\n",
        "        if False:\n",
        (SPEC + "::test_a_broken_entry_point_is_one_line_naming_it",),
    ),
    # ------------------------------------------------- machines: rig.kind selects a registered kind
    Mutant(
        "machines: a machine's Gymnasium id without its default machine and task",
        "hydromj/envs/gym_env.py",
        "DualRamEnv([*get_kind(machine).default_overrides, *overrides], **kwargs)",
        "DualRamEnv([*overrides], **kwargs)",
        (ENVS + "::test_each_machine_kinds_id_is_its_default_machine_and_task_with_the_overrides_added",),
    ),
    Mutant(
        "machines: a machine's vector id without its default machine and task",
        "hydromj/envs/vector_env.py",
        "DualRamVectorEnv(num_envs, [*get_kind(machine).default_overrides, *overrides], **kwargs)",
        "DualRamVectorEnv(num_envs, [*overrides], **kwargs)",
        (ENVS + "::test_each_machine_kinds_id_is_its_default_machine_and_task_with_the_overrides_added",),
    ),
    Mutant(
        "machines: only the chosen kind checks its keys",
        "hydromj/config/checks.py",
        "    for each in machine_kinds():  # every kind's keys are in the config: each checks its own\n",
        "    for each in [kind]:\n",
        (MACH,),
    ),
    Mutant(
        "machines: the kind's own early check skipped",
        "hydromj/config/checks.py",
        "    kind.check(cfg)\n",
        "",
        (MACH,),
    ),
    Mutant(
        "machines: the kind's cylinder check skipped",
        "hydromj/config/checks.py",
        "    kind.check_cylinders(cfg, cylinders, lambda actuator, field_name: ",
        "    (lambda *_: None)(cfg, cylinders, lambda actuator, field_name: ",
        (MACH,),
    ),
    Mutant(
        "machines: the ram rig built whatever the kind",
        "hydromj/config/adapters.py",
        "        rig = kind.build(cfg, BuildInputs(",
        '        rig = get_kind("rams").build(cfg, BuildInputs(',
        (MACH,),
    ),
    Mutant(
        "machines: identification accepts a machine it cannot replay",
        "hydromj/identify/run.py",
        "    if not config_mod.machine(cfg).replayable:\n",
        "    if False:\n",
        (IDT + "::test_bad_input_exits_2_with_one_line_naming_the_key",),
    ),
    Mutant(
        "survivor: a lock-step learner keeps waiting for a peer the physics found lost",
        "hydromj/deploy/learner.py",
        '        if packet.kind == "beat":\n            self.take_alive(packet)\n        self.inbox.append(packet)',
        "        self.inbox.append(packet)",
        (DEP + "::test_a_lockstep_learner_stops_waiting_for_a_peer_the_physics_found_lost",),
    ),
    # ------------------------------------------------- the API reference (docs/api_extension.py)
    Mutant(
        "an undocumented constant (not on the site) linked",
        "docs/api_extension.py",
        "return rendered(parent) and obj.has_docstrings",
        "return rendered(parent)",
        (API + "::test_roles_resolve_from_the_docstring_outwards_or_become_code",),
    ),
    Mutant(
        "a role's ~ prefix ignored",
        "docs/api_extension.py",
        'title = target.rsplit(".", 1)[-1] if content.startswith("~") else target',
        "title = target",
        (API + "::test_roles_resolve_from_the_docstring_outwards_or_become_code",),
    ),
    Mutant(
        "roles resolved as absolute paths only",
        "docs/api_extension.py",
        'candidates.append(f"{base}.{rest}" if rest else base)',
        "pass",
        (API + "::test_roles_resolve_from_the_docstring_outwards_or_become_code",),
    ),
    Mutant(
        "a re-binding (RamParameters = CylinderParameters) not followed",
        "docs/api_extension.py",
        "if isinstance(value, griffe.ExprName):",
        "if isinstance(value, griffe.ExprName) and False:",
        (API + "::test_the_front_page_documents_each_public_name_from_its_defining_module",),
    ),
    Mutant(
        "the lazily imported names not exported from the package",
        "docs/api_extension.py",
        "pkg.exports = list(public)",
        "pkg.exports = None",
        (API + "::test_the_front_page_documents_each_public_name_from_its_defining_module",),
    ),
    # ------------------------------------------------- the tutorials' installs (tests/test_docs_tutorials.py)
    Mutant(
        "the RL tutorial names no extra (its PPO section imports stable_baselines3)",
        "docs/tutorials/rl.md",
        '**Install:** `pip install ".[examples]"`',
        "**Install:** `pip install .`",
        (TUT + "::test_each_tutorial_names_the_extras_that_provide_its_imports",),
    ),
    Mutant(
        "the RL tutorial's install line removed",
        "docs/tutorials/rl.md",
        '**Install:** `pip install ".[examples]"` (the README\'s set-up plus the `examples` extra: Stable-Baselines3,\n'
        "for the PPO section).\n",
        "",
        (TUT + "::test_each_tutorial_names_the_extras_that_provide_its_imports",),
    ),
    Mutant(
        "distributions mapped to import names by their names alone (hydra-core -> hydra_core)",
        "tests/test_docs_tutorials.py",
        "if any(_normalized(owner) in distributions for owner in owners):",
        "if False:",
        (TUT + "::test_the_mapping_reads_pyproject_and_the_installed_distributions",),
    ),
    # ------------------------------------------------- Gymnasium ids registered by `import hydromj`
    Mutant(
        "import hydromj registers nothing (only import hydromj.envs does)",
        "hydromj/__init__.py",
        "from hydromj import envs as _envs  # noqa: F401  # registers the Gymnasium ids; imports gymnasium alone\n",
        "",
        (ENVS + "::test_import_hydromj_registers_the_ids_by_string_without_mujoco_or_torch",),
    ),
    Mutant(
        "the ids registered again on every (re)import",
        "hydromj/envs/__init__.py",
        "if ENV_ID not in gymnasium.registry:",
        "if True:",
        (ENVS + "::test_import_hydromj_registers_the_ids_by_string_without_mujoco_or_torch",),
    ),
    Mutant(
        "the registration imports the env's module (MuJoCo) eagerly",
        "hydromj/envs/__init__.py",
        "import gymnasium\n",
        "import gymnasium\n\nfrom hydromj.envs import gym_env  # noqa: F401\n",
        (ENVS + "::test_import_hydromj_registers_the_ids_by_string_without_mujoco_or_torch",),
    ),
    # ------------------------------------------------ the volume law, the packed layout, the kernel's cache
    Mutant(
        "fault check ignores the cap chamber",
        "hydromj/hydraulics/kernel.py",
        "if v1 <= 0.0 or v2 <= 0.0:",
        "if v2 <= 0.0:",
        (H + "::test_chamber_volumes_are_the_cap_and_rod_sides_of_the_stroke",),
    ),
    Mutant(
        "stiff modes: the oil column at the rod end",
        "hydromj/hydraulics/parameters.py",
        "chamber_volumes.py_func(self.packed(), 0.0)",
        "chamber_volumes.py_func(self.packed(), self.stroke)",
        (H + "::test_balanced_pressures_and_fastest_mode_closed_forms",),
    ),
    Mutant(
        "batched step: every column with the first cylinder's geometry",
        "hydromj/hydraulics/servo.py",
        "out[j] = params[rig[j], cylinder[j]]",
        "out[j] = params[rig[0], cylinder[0]]",
        (H + "::test_each_column_of_a_batched_step_is_that_cylinder_stepped_alone",),
    ),
    Mutant(
        "index A2 reads the piston area",
        "hydromj/hydraulics/servo.py",
        'A2 = column("annulus_area")',
        'A2 = column("piston_area")',
        (H + "::test_packed_row_is_the_valve_block_then_the_cylinders_own_and_each_index_reads_its_field",),
    ),
    Mutant(
        "a column missing from the layout raises no message naming it",
        "hydromj/hydraulics/layout.py",
        "    if field not in layout:\n",
        "    if False:\n",
        (H + "::test_the_compiled_code_does_not_import_against_a_layout_without_one_of_its_columns",),
    ),
    Mutant(
        "layout check lets a dropped field through",
        "hydromj/hydraulics/parameters.py",
        "if (count := list(packed).count(name)) != 1:",
        "if (count := list(packed).count(name)) > 1:",
        (H + "::test_a_packed_layout_that_drops_repeats_or_invents_a_field_is_refused",),
    ),
    Mutant(
        "stale caches: only the entry point's forgotten",
        "hydromj/hydraulics/jit_cache.py",
        "                _forget(function)\n",
        "                _forget(entry)\n",
        (JIT + "::test_an_edit_of_the_volume_law_reaches_the_cached_kernel",),
    ),
    Mutant(
        "compiled functions reached through a module attribute not walked",
        "hydromj/hydraulics/jit_cache.py",
        "                if isinstance(member, Dispatcher):\n",
        "                if False:\n",
        (JIT + "::test_the_kernel_is_made_of_the_modules_its_compiled_code_reaches",),
    ),
    Mutant(
        "a function's sources: its own module alone",
        "hydromj/hydraulics/jit_cache.py",
        "for m in sorted(graph[f])).encode()",
        "for m in [f.py_func.__module__]).encode()",
        (JIT + "::test_an_edit_of_the_volume_law_reaches_the_cached_kernel",),
    ),
    Mutant(
        "module-level assignments not followed to their modules",
        "hydromj/hydraulics/jit_cache.py",
        "elif isinstance(statement, ast.Assign | ast.AnnAssign | ast.AugAssign) and statement.value:",
        "elif False:",
        (JIT + "::test_the_kernel_is_made_of_the_modules_its_compiled_code_reaches",),
    ),
]


def _copy_repo(dest: Path) -> Path:
    shutil.copytree(REPO, dest, ignore=IGNORE)
    return dest


def _apply(root: Path, mutant: Mutant) -> None:
    path = root / mutant.path
    text = path.read_text()
    count = text.count(mutant.old)
    if count != 1:
        raise ValueError(f"{mutant.name}: {mutant.old!r} occurs {count} times in {mutant.path} (need exactly 1)")
    path.write_text(text.replace(mutant.old, mutant.new))


def _pytest(root: Path, tests: tuple[str, ...], timeout: float) -> tuple[int, float, str]:
    env = dict(os.environ, PYTHONPATH=str(root), MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return -9, time.perf_counter() - start, "timeout"
    tail = (proc.stdout + proc.stderr).strip().splitlines()
    return proc.returncode, time.perf_counter() - start, tail[-1] if tail else ""


def check(mutant: Mutant | None, tests: tuple[str, ...], timeout: float) -> tuple[str, int, float, str]:
    """Run ``tests`` on a copy with ``mutant`` applied (None: unmutated)."""
    with tempfile.TemporaryDirectory(prefix="hydromj-mutant-") as tmp:
        root = _copy_repo(Path(tmp) / "repo")
        if mutant is not None:
            _apply(root, mutant)
        rc, wall, tail = _pytest(root, tests, timeout)
    return (mutant.name if mutant else "(unmutated)"), rc, wall, tail


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2, help="mutants run at once")
    parser.add_argument("--only", default="", help="comma-separated substrings of mutant names or paths")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = parser.parse_args(argv)
    chosen = MUTANTS
    if args.only:
        keys = [k.strip() for k in args.only.split(",") if k.strip()]
        chosen = [m for m in MUTANTS if any(k in m.name or k in m.path for k in keys)]
    if args.list:
        for m in chosen:
            print(f"{m.path:32} {m.name}  -> {' '.join(m.tests)}")
        return 0
    # Every mutant must apply cleanly to the current code before anything runs.
    with tempfile.TemporaryDirectory() as tmp:
        root = _copy_repo(Path(tmp) / "repo")
        for m in chosen:
            _apply(root, m)
            (root / m.path).write_text((REPO / m.path).read_text())
    all_tests = tuple(sorted({t for m in chosen for t in m.tests}))
    name, rc, wall, tail = check(None, all_tests, args.timeout)
    if rc != 0:
        print(f"the unmutated code fails its selected tests ({tail}); fix that first", file=sys.stderr)
        return 2
    print(f"unmutated: selected tests pass ({wall:.0f} s)", flush=True)
    survivors, killed = [], 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(check, m, m.tests, args.timeout): m for m in chosen}
        for future in concurrent.futures.as_completed(futures):
            m = futures[future]
            name, rc, wall, tail = future.result()
            verdict = "survived" if rc == 0 else "killed"
            if rc == 0:
                survivors.append(m)
            else:
                killed += 1
            print(f"{verdict:8} {wall:5.0f} s  {m.path}: {m.name}  [{tail}]", flush=True)
    total = len(chosen)
    print(f"\nkilled {killed} of {total} mutants ({100.0 * killed / max(total, 1):.0f} %)")
    for m in survivors:
        print(f"  SURVIVED: {m.path}: {m.name}")
    return 0 if not survivors else 1


if __name__ == "__main__":
    sys.exit(main())
