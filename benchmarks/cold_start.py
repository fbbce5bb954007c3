"""Cold start: seconds from ``gymnasium.make`` to the first step with an empty numba cache.

Each case runs in a fresh Python process whose ``NUMBA_CACHE_DIR`` is a new empty folder, so
every compiled function it touches compiles from source, as on a fresh install. Prints, per
case, the import time and the seconds from ``gymnasium.make`` (or ``make_vec``) to the end of
the first ``step`` (reset included), then the same with the cache that run left behind (a
second start). Cases: the single env and the batched env of ``--num-envs`` arms::

    python benchmarks/cold_start.py [--env-id FlexArm2BT-v0] [--num-envs 8]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import gymnasium as gym
import numpy as np
import flexarm_env  # noqa: F401
t_import = time.perf_counter() - t0
env_id, num_envs = sys.argv[1], int(sys.argv[2])
t0 = time.perf_counter()
if num_envs:
    env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
else:
    env = gym.make(env_id)
env.reset(seed=0)
env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
print(json.dumps({"import": t_import, "make_to_first_step": time.perf_counter() - t0}))
"""


def _start(env_id: str, num_envs: int, cache: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", _CHILD, env_id, str(num_envs)], env=env,
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env-id", default="FlexArm2BT-v0", help="environment id")
    parser.add_argument("--num-envs", type=int, default=8, help="arms of the batched case")
    args = parser.parse_args(argv)
    if args.num_envs < 1:
        parser.error("--num-envs must be >= 1")
    print(f"# {args.env_id}: seconds, fresh numba cache (NUMBA_CACHE_DIR empty), then warm")
    print(f"{'case':<22} {'import':>7} {'cold: make->step':>17} {'warm: make->step':>17}")
    for name, num_envs in (("single env", 0), (f"batched, {args.num_envs} arms", args.num_envs)):
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            cold = _start(args.env_id, num_envs, cache)
            warm = _start(args.env_id, num_envs, cache)
        print(f"{name:<22} {cold['import']:>7.1f} {cold['make_to_first_step']:>17.1f} "
              f"{warm['make_to_first_step']:>17.1f}", flush=True)


if __name__ == "__main__":
    main()
