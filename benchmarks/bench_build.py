"""Time to build a batched model: ``python benchmarks/bench_build.py``.

For each rig (the paper's, the N = 3 chain, the two arms) and each B in
``--rigs`` (default 125, 500, 1000), times :func:`hydromj.rig.build_batched_model`
(the decimal-block build: a spec of 10**k copies is ten attaches of the one
of 10**(k-1)) split into MjSpec work and MuJoCo's compile, and the whole
:class:`hydromj.simulator.RigSimulator` construction (model, MjData, name
resolution, hydraulics). For B <= ``--plain-up-to`` (default 500) it also times
the plain build (one rig attached B times into one spec), whose attach cost
grows with the spec it attaches into, so quadratically in B.

Target: 1000 copies of the paper rig build in <= 2 s.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import environment, print_table, write_results_json  # noqa: E402

from hydromj import config  # noqa: E402
from hydromj.rig import RIG_SPACING_M, _world_like, batched_spec, rig_prefix  # noqa: E402
from hydromj.simulator import RigSimulator  # noqa: E402

RIGS = {
    "paper rig": ["task=sine"],
    "chain N = 3": ["task=sine", "rig=chain", "rig.n_rams=3"],
    "two arms": ["rig=two_arms", "task=carry"],
}


def plain_build_s(rig_spec: mujoco.MjSpec, n_rigs: int) -> float:
    """Seconds to attach one rig ``n_rigs`` times into one spec and compile it."""
    start = time.perf_counter()
    world = _world_like(rig_spec)
    for b in range(n_rigs):
        world.attach(rig_spec, prefix=rig_prefix(b), frame=world.worldbody.add_frame(pos=[0, RIG_SPACING_M * b, 0]))
    world.compile()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", type=int, nargs="+", default=[125, 500, 1000])
    parser.add_argument("--plain-up-to", type=int, default=500, help="time the plain build up to this B")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    env = environment()
    print(f"mujoco {env['mujoco']}, {env['cpu']} ({env['cpu_count']} cpus)")
    rows = []
    for label, overrides in RIGS.items():
        rig = config.rig_description(config.compose(overrides))
        spec = rig.spec.copy()
        for key in list(spec.keys):
            spec.delete(key)
        for n in args.rigs:
            t0 = time.perf_counter()
            batched = batched_spec(rig.spec, n)
            t1 = time.perf_counter()
            batched.compile()
            t2 = time.perf_counter()
            RigSimulator(rig, n, timestep=1e-3)
            t3 = time.perf_counter()
            plain = plain_build_s(spec, n) if n <= args.plain_up_to else None
            rows.append(
                {
                    "rig": label,
                    "B": n,
                    "spec_s": t1 - t0,
                    "compile_s": t2 - t1,
                    "simulator_s": t3 - t2,
                    "plain_s": plain,
                }
            )
            print(f"{label}, B = {n}: {t2 - t0:.2f} s", flush=True)
    print_table(
        f"{'rig':>12} {'B':>5} {'spec[s]':>8} {'compile[s]':>10} {'build[s]':>8} {'simulator[s]':>12} {'plain[s]':>8}",
        (
            f"{r['rig']:>12} {r['B']:>5} {r['spec_s']:8.2f} {r['compile_s']:10.2f} {r['spec_s'] + r['compile_s']:8.2f}"
            f" {r['simulator_s']:12.2f} {'-' if r['plain_s'] is None else format(r['plain_s'], '8.2f'):>8}"
            for r in rows
        ),
    )
    print("build = spec + compile (build_batched_model); simulator = the whole RigSimulator; plain = B attaches")
    write_results_json(args.json, {"environment": env, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
