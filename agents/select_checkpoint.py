"""Pick a training run's best checkpoint on validation episodes.

``EvalCallback`` keeps the model with the best mean return over a few episodes that differ at
every evaluation, which is a noisy choice, and it never looks at the success rate. This
command evaluates every checkpoint of an :mod:`agents.train` run (``checkpoints/``, then
``best_model.zip`` and ``model.zip``) with :func:`agents.evaluate.evaluate` on the same fixed
validation episodes, by default seeds 5000-5049, disjoint from the evaluation episodes of
``docs/results.md`` (1000-1049) so that the choice does not see the test set. The best is the
highest success rate, then the highest return. It writes ``selection.json`` (each model's
steps, success rate and return) and ``selection.png`` (both against training steps: the
run's validation learning curve).

    python -m agents.select_checkpoint runs/residual --task reach --out results/select
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

from agents.cliutils import OneLineErrorParser
from agents.run_folder import VALIDATION_SEED

__all__ = ["VALIDATION_SEED", "candidates", "main", "run_settings", "select"]


def candidates(run: str) -> list[tuple[str, int | None]]:
    """``(model .zip, training steps or None)`` of every model of run folder `run`:
    its checkpoints by steps, then ``best_model.zip`` and ``model.zip`` (steps unknown)."""
    from agents.evaluate import CHECKPOINT

    found: list[tuple[str, int | None]] = []
    folder = os.path.join(run, "checkpoints")
    if os.path.isdir(folder):
        for name in os.listdir(folder):
            stem, ext = os.path.splitext(name)
            match = CHECKPOINT.fullmatch(stem)
            if ext == ".zip" and match and match.group(1) == "rl_model":
                found.append((os.path.join(folder, name), int(match.group(2))))
    found.sort(key=lambda item: item[1])
    for name in ("best_model.zip", "model.zip"):
        if os.path.isfile(os.path.join(run, name)):
            found.append((os.path.join(run, name), None))
    return found


def run_settings(run: str, task: str | None = None
                 ) -> tuple[str, str, str | None, int | None]:
    """``(algo, env id, task, seed)`` of :mod:`agents.train` run folder `run` (its
    ``config.yaml``); `task` if given, else the run's ``env_kwargs`` task (``None``: the
    env's default). Raises ``UserError`` for a folder that is not a run."""
    import yaml

    from agents.evaluate import UserError

    path = os.path.join(run, "config.yaml")
    if not os.path.isfile(path):
        raise UserError(f"{run} is not an agents.train run folder (no config.yaml)")
    with open(path, encoding="utf-8") as stream:
        config = yaml.safe_load(stream)
    return (config["algo"], config.get("env_id", "FlexArm2BT-v0"),
            task or (config.get("env_kwargs") or {}).get("task"), config.get("seed"))


def select(run: str, algo: str, env_id: str = "FlexArm2BT-v0", task: str | None = None,
           episodes: int = 50, seed: int = VALIDATION_SEED) -> dict[str, Any]:
    """Evaluate every model of `run` on the validation episodes; returns the selection record
    (``models``: one row a model; ``best``: the chosen row)."""
    from agents.evaluate import PolicySpec, UserError, evaluate

    models = candidates(run)
    if not models:
        raise UserError(f"{run} holds no model (no checkpoints/, best_model.zip or model.zip)")
    specs = [PolicySpec(algo, path, f"{algo}:{path}") for path, _ in models]
    results, _ = evaluate(specs, env_id, task, episodes, seed)
    rows = []
    for (path, steps), entry in zip(models, results["policies"].values(), strict=True):
        summary = entry["summary"]
        rows.append({"model": path, "steps": steps, "success_rate": summary["success_rate"],
                     "return_mean": summary["return_mean"],
                     "rms_tip_deflection_mean": summary["rms_tip_deflection_mean"]})
    best = max(rows, key=lambda r: (r["success_rate"], r["return_mean"]))
    return {"run": run, "algo": algo, "env_id": env_id, "task": results["task"],
            "episodes": episodes, "seed": seed, "models": rows, "best": best}


def plot_selection(record: dict[str, Any], path: str) -> None:
    """Validation success rate and return against training steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in record["models"] if r["steps"] is not None]
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
    steps = [r["steps"] for r in rows]
    ax1.plot(steps, [r["success_rate"] for r in rows], "o-")
    ax2.plot(steps, [r["return_mean"] for r in rows], "o-")
    ax1.set_ylabel("success rate")
    ax2.set_ylabel("mean return")
    ax2.set_xlabel("training steps")
    ax1.set_title(f"{record['run']}: {record['episodes']} validation episodes "
                  f"(seeds {record['seed']}-{record['seed'] + record['episodes'] - 1})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(prog="python -m agents.select_checkpoint",
                                description="Evaluate every checkpoint of an agents.train "
                                            "run on fixed validation episodes and pick the "
                                            "best (success rate, then return).")
    parser.add_argument("run", help="an agents.train run folder")
    parser.add_argument("--task", choices=("reach", "suppress"), default=None,
                        help="task (default: the run's, else the env's)")
    parser.add_argument("--episodes", type=int, default=50,
                        help="validation episodes (default %(default)s)")
    parser.add_argument("--seed", type=int, default=VALIDATION_SEED,
                        help="seed of validation episode 0 (default %(default)s)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="folder for selection.json and selection.png")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from agents.evaluate import UserError

    args = build_parser().parse_args(argv)
    try:
        algo, env_id, task, _ = run_settings(args.run, args.task)
        if args.episodes < 1:
            raise UserError(f"--episodes must be >= 1, got {args.episodes}")
        record = select(args.run, algo, env_id, task, args.episodes, args.seed)
    except UserError as exc:
        print(f"python -m agents.select_checkpoint: error: {exc}", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "selection.json"), "w", encoding="utf-8") as stream:
        json.dump(record, stream, indent=2)
        stream.write("\n")
    plot_selection(record, os.path.join(args.out, "selection.png"))
    best = record["best"]
    print(f"best: {best['model']} (success {best['success_rate']:.2f}, return "
          f"{best['return_mean']:.2f} on {args.episodes} validation episodes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
