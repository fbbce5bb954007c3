"""The reference agents shipped with the package, by short name.

Each agent is an SB3 model with its ``VecNormalize`` statistics in rl_zoo3's layout under
:data:`SHIPPED_DIR` (``agents/trained/<algo>/<env id>_<n>/``: ``<env id>.zip`` and
``<env id>/{config.yml, vecnormalize.pkl, args.yml}``), so that both ``python -m
agents.evaluate --policy <name>`` and ``python -m rl_zoo3.enjoy --algo <algo> --env <env id>
--gym-packages flexarm_env -f agents/trained --exp-id <n>`` load it. ``index.yaml`` there
names each one: its algorithm, env id, task, folder and how it was made.

    python -m agents.shipped list
    python -m agents.shipped add NAME --run DIR --algo ppo --task reach --made-by "..."
    python -m agents.shipped add NAME --replace --run DIR ...   # retrained: same folder
    python -m agents.shipped evaluate --out results/shipped   # the tables of docs/results.md

``evaluate`` runs, for each task, the model-based baselines and every shipped agent of that
task on the 50 evaluation episodes of ``docs/results.md`` (seeds 1000-1049).
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.cliutils import OneLineErrorParser

__all__ = ["SHIPPED_DIR", "ShippedAgent", "add_agent", "main", "save_without_optimizer_state",
           "shipped_agents"]

#: Where the shipped agents live (inside the package, so wheels carry them).
SHIPPED_DIR = Path(__file__).resolve().parent / "trained"
INDEX = SHIPPED_DIR / "index.yaml"
#: The evaluation episodes of ``docs/results.md``.
EPISODES, SEED = 50, 1000
#: Model-based rows evaluated before and after the shipped agents, by task (the rows of the
#: tables in docs/results.md).
BASELINES = {"reach": (("lqr", "lqr-output", "mpc", "mpc-output"), ("pd", "zero")),
             "suppress": (("lqr", "lqr-output", "mpc", "mpc-output"), ("pd", "zero", "optimal"))}
#: Largest model file shipped [bytes].
MAX_BYTES = 1_000_000


@dataclass(frozen=True)
class ShippedAgent:
    """One entry of ``index.yaml``."""

    name: str
    algo: str
    env_id: str
    task: str
    folder: str
    made_by: str

    @property
    def path(self) -> Path:
        """The zoo experiment folder (``<algo>/<env id>_<n>``)."""
        return SHIPPED_DIR / self.folder

    @property
    def model(self) -> Path:
        return self.path / f"{self.env_id}.zip"

    @property
    def exp_id(self) -> int:
        return int(self.folder.rsplit("_", 1)[1])


def shipped_agents() -> dict[str, ShippedAgent]:
    """Every shipped agent by name (empty without an index)."""
    import yaml

    if not INDEX.is_file():
        return {}
    entries = yaml.safe_load(INDEX.read_text(encoding="utf-8")) or {}
    return {name: ShippedAgent(name=name, **entry) for name, entry in entries.items()}


def save_without_optimizer_state(zip_path: str, algo: str, dest: str) -> None:
    """Save the `algo` model in `zip_path` to `dest` with every optimizer's state (Adam's
    moment estimates) emptied. The policy acts exactly as before; training it further
    restarts the moments. A trained PPO zip shrinks to about a third (the moments are two
    more copies of the weights)."""
    import torch
    from rl_zoo3.utils import ALGOS

    model = ALGOS[algo].load(zip_path, device="cpu")
    for name in model._get_torch_save_params()[0]:
        part: Any = model
        for attribute in name.split("."):
            part = getattr(part, attribute)
        if isinstance(part, torch.optim.Optimizer):
            part.state.clear()
    model.save(dest)


def add_agent(name: str, run: str | os.PathLike[str], algo: str, task: str, made_by: str,
              env_id: str = "FlexArm2BT-v0", model: str | None = None,
              replace: bool = False) -> ShippedAgent:
    """Copy a run folder's model (``best_model.zip`` if there is one, else ``model.zip``, or
    `model`; saved again without its optimizer state, :func:`save_without_optimizer_state`),
    its normalisation and zoo's saved settings into a new experiment folder and index it;
    with `replace`, into the folder of the shipped agent `name` (same algorithm and env id),
    whose files it replaces once the new model has been written. Raises ``ValueError`` for a
    taken name (an unknown one with `replace`), a missing file or a model over
    :data:`MAX_BYTES`."""
    import yaml

    from agents.evaluate import PolicySpec, UserError, resolve_model
    from agents.run_folder import RunPaths

    agents = shipped_agents()
    if replace:
        old = agents.get(name)
        if old is None:
            raise ValueError(f"no shipped agent is named {name!r} (shipped: "
                             f"{', '.join(agents) or 'none'})")
        if (old.algo, old.env_id) != (algo, env_id):
            raise ValueError(f"{name!r} is {old.algo} on {old.env_id}; its replacement must "
                             f"be too, got {algo} on {env_id}")
        folder = old.folder
    elif name in agents:
        raise ValueError(f"a shipped agent is already named {name!r}")
    else:
        exp = 1 + sum(a.algo == algo and a.env_id == env_id for a in agents.values())
        folder = f"{algo}/{env_id}_{exp}"
    try:
        zip_path, norm_path = resolve_model(PolicySpec(algo, str(model or run), name))
    except UserError as exc:
        raise ValueError(str(exc)) from None
    paths = RunPaths(str(run), env_id)
    target = SHIPPED_DIR / folder
    SHIPPED_DIR.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=SHIPPED_DIR) as scratch:
        stripped = os.path.join(scratch, f"{env_id}.zip")
        save_without_optimizer_state(zip_path, algo, stripped)
        size = os.path.getsize(stripped)
        if size > MAX_BYTES:
            raise ValueError(f"{zip_path} is {size} bytes without its optimizer state, over "
                             f"{MAX_BYTES}")
        if replace:
            shutil.rmtree(target)
        (target / env_id).mkdir(parents=True, exist_ok=False)
        shutil.move(stripped, target / f"{env_id}.zip")
    if norm_path is not None:
        shutil.copyfile(norm_path, target / env_id / "vecnormalize.pkl")
    for source, dest in ((paths.zoo_config, "config.yml"),
                         (os.path.join(paths.zoo_params, "args.yml"), "args.yml")):
        if os.path.isfile(source):
            shutil.copyfile(source, target / env_id / dest)
    if os.path.isfile(paths.config):
        shutil.copyfile(paths.config, target / "config.yaml")
    entries = {a.name: {k: getattr(a, k) for k in ("algo", "env_id", "task", "folder",
                                                     "made_by")} for a in agents.values()}
    entries[name] = {"algo": algo, "env_id": env_id, "task": task, "folder": folder,
                     "made_by": made_by}
    INDEX.write_text(yaml.safe_dump(entries, sort_keys=True), encoding="utf-8")
    return shipped_agents()[name]


def evaluate_shipped(out: str, episodes: int = EPISODES, seed: int = SEED) -> list[str]:
    """Evaluate the baselines and the shipped agents task by task; returns the written
    ``results.md`` paths."""
    from agents.evaluate import main as evaluate_main

    written = []
    agents = shipped_agents()
    for task, (before, after) in BASELINES.items():
        names = [a.name for a in agents.values() if a.task == task]
        folder = os.path.join(out, task)
        evaluate_main(["--policy", *before, *names, *after, "--task", task, "--episodes",
                       str(episodes), "--seed", str(seed), "--force", "--out", folder])
        written.append(os.path.join(folder, "results.md"))
    return written


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(prog="python -m agents.shipped",
                                description="List, add and evaluate the shipped reference "
                                            "agents.")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the shipped agents and where they are")
    add = sub.add_parser("add", help="ship a trained run's model under a short name")
    add.add_argument("name")
    add.add_argument("--run", required=True, help="an agents.train run folder")
    add.add_argument("--model", default=None, help="a model .zip of the run (default: best)")
    add.add_argument("--algo", required=True, choices=("ppo", "sac", "tqc"))
    add.add_argument("--task", required=True, choices=("reach", "suppress"))
    add.add_argument("--env", default="FlexArm2BT-v0")
    add.add_argument("--made-by", required=True, help="how it was trained (one line)")
    add.add_argument("--replace", action="store_true",
                     help="replace the shipped agent NAME (its folder and index entry)")
    ev = sub.add_parser("evaluate", help="baselines and shipped agents on the evaluation "
                                         "episodes of docs/results.md")
    ev.add_argument("--out", default="results/shipped")
    ev.add_argument("--episodes", type=int, default=EPISODES)
    ev.add_argument("--seed", type=int, default=SEED)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "list":
        for agent in shipped_agents().values():
            print(f"{agent.name}: {agent.algo} on {agent.env_id} {agent.task}, "
                  f"{agent.path} ({agent.made_by})")
        return 0
    if args.command == "add":
        try:
            agent = add_agent(args.name, args.run, args.algo, args.task, args.made_by,
                              args.env, args.model, replace=args.replace)
        except (ValueError, FileExistsError) as exc:
            print(f"python -m agents.shipped: error: {exc}")
            return 2
        print(f"shipped {agent.name} at {agent.path}")
        return 0
    for path in evaluate_shipped(args.out, args.episodes, args.seed):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
