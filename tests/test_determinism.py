"""Same seed, same metrics: across torch thread counts, batch sizes and runs.

Across torch's intra-op thread counts the learning runs are bit-identical.
Across batch sizes they are not bit-identical (torch's vectorised kernels
round the last bit differently for other tensor sizes), so trial i of a batch
of 4 is compared with the same trial run alone (its trial offset) to 1e-9
relative; study workers and resumes are byte-identical (``tests/test_study.py``),
and the PettingZoo interface equals the native trainer (``tests/test_envs.py``).
"""

from __future__ import annotations

import numpy as np
import torch

from hydromj import config
from hydromj.runner import run

SHORT = [
    "task=sine",
    "task.baseline_s=2",
    "task.learn_s=8",
    "task.exploit_s=2",
    "record.mcap=false",
    "comm=true",
    "sensors.load_cell_noise=0.2",
    "comm.drop_prob=0.2",
]


def _exploit(result, key="rms_force_N"):
    return np.asarray(result.phases["exploit"][key])


def test_same_metrics_across_torch_thread_counts():
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        one = run(config.compose([*SHORT, "trials=3"]), progress=False, trace_rigs=())
        torch.set_num_threads(2)
        two = run(config.compose([*SHORT, "trials=3"]), progress=False, trace_rigs=())
    finally:
        torch.set_num_threads(before)
    for key in ("rms_force_N", "p2p_force_N", "c1"):
        assert np.array_equal(_exploit(one, key), _exploit(two, key)), key
    assert np.array_equal(one.extra["reinits"], two.extra["reinits"])


def test_a_trial_does_not_depend_on_its_batch():
    batch = run(config.compose([*SHORT, "trials=4"]), progress=False, trace_rigs=())
    for trial in (0, 2):
        alone = run(config.compose([*SHORT, "trials=1"]), progress=False, trace_rigs=(), trial_offset=trial)
        for key in ("rms_force_N", "p2p_force_N", "c1"):
            np.testing.assert_allclose(_exploit(alone, key)[0], _exploit(batch, key)[trial], rtol=1e-9, err_msg=key)
    # ... and the trials of the batch are different trials (their own noise and losses).
    assert len(set(_exploit(batch).round(12))) == 4
