"""Results across training seeds, aggregated with rliable.

Each run of a group (one configuration, several seeds) gets its best checkpoint chosen on the
validation episodes (:mod:`agents.select_checkpoint`, seeds 5000-5049), and that model is
scored on the evaluation episodes of ``docs/results.md`` (seeds 1000-1049). Across the runs of
a group, rliable gives the interquartile mean (IQM) of the success rate and of the return with
95 % stratified-bootstrap intervals, and the performance profile of the success rate (the
fraction of runs above each threshold). The learning curves are the validation success rate
and return of every checkpoint, mean and 95 % bootstrap interval over the runs, against
training steps and against wall-clock time (from each run's ``train_*.monitor.csv``).
``--baseline lqr`` scores a model-based policy on the same episodes: a row of the table and
a dashed line on the curves.

    python -m agents.seeds --group residual-ppo=runs/rppo-s0,runs/rppo-s1 --baseline lqr \
        --out results/seeds

writes ``seeds.json``, ``seeds.md``, ``curves.png`` and ``profile.png`` in ``--out``; each
run's ``selection.json`` (under ``--out/<group>/<run>/``) is reused when it is there.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.cliutils import OneLineErrorParser

__all__ = ["aggregate", "main", "run_seconds", "score_run"]

#: The evaluation episodes of docs/results.md.
TEST_EPISODES, TEST_SEED = 50, 1000
#: Bootstrap resamples of the intervals.
REPS = 5000


def run_seconds(run: str, steps: Sequence[int]) -> list[float | None]:
    """Wall-clock seconds of training at each of `steps`, from the run's monitor files
    (``train_<steps done>.monitor.csv``, one a start or resume; a resumed part adds its time
    to the parts before it). ``None`` past the last recorded episode."""
    parts = []
    for path in glob.glob(os.path.join(run, "train_*.monitor.csv")):
        shift = os.path.basename(path)[len("train_"):-len(".monitor.csv")]
        if shift.isdigit():
            parts.append((int(shift), path))
    ends_steps: list[float] = []
    ends_time: list[float] = []
    offset = 0.0
    for shift, path in sorted(parts):
        data = np.genfromtxt(path, delimiter=",", skip_header=2, usecols=(1, 2), ndmin=2)
        if data.size == 0:
            continue
        ends_steps.extend(shift + np.cumsum(data[:, 0]))
        ends_time.extend(offset + data[:, 1])
        offset = ends_time[-1]
    if not ends_steps:
        return [None] * len(steps)
    xs, ts = np.concatenate(([0.0], ends_steps)), np.concatenate(([0.0], ends_time))
    return [float(np.interp(s, xs, ts)) if s <= xs[-1] else None for s in steps]


def score_run(run: str, folder: str, task: str | None, episodes: int, seed: int,
              test_episodes: int = TEST_EPISODES) -> dict[str, Any]:
    """Select `run`'s best checkpoint on the validation episodes (cached in `folder`) and
    score it on the evaluation episodes."""
    from agents.evaluate import PolicySpec, evaluate
    from agents.select_checkpoint import candidates, run_settings, select

    algo, env_id, task, run_seed = run_settings(run, task)
    cache = os.path.join(folder, "selection.json")
    record = None
    if os.path.isfile(cache):
        with open(cache, encoding="utf-8") as stream:
            record = json.load(stream)
        models = [path for path, _ in candidates(run)]
        if ((record["episodes"], record["seed"], record["run"]) != (episodes, seed, run)
                or (task is not None and record["task"] != task)
                or [r["model"] for r in record["models"]] != models):
            record = None  # other episodes or task, or the run has changed (resumed, pruned)
    if record is None:
        record = select(run, algo, env_id, task, episodes, seed)
        os.makedirs(folder, exist_ok=True)
        with open(cache, "w", encoding="utf-8") as stream:
            json.dump(record, stream, indent=2)
            stream.write("\n")
    best = record["best"]["model"]
    results, _ = evaluate([PolicySpec(algo, best, f"{algo}:{best}")], env_id, record["task"],
                          test_episodes, TEST_SEED, verbose=False)
    summary = next(iter(results["policies"].values()))["summary"]
    curve = [r for r in record["models"] if r["steps"] is not None]
    steps = [r["steps"] for r in curve]
    return {"run": run, "seed": run_seed, "env_id": env_id, "task": record["task"],
            "model": best,
            "test_success_rate": summary["success_rate"], "test_return": summary["return_mean"],
            "test_rms_tip_deflection": summary["rms_tip_deflection_mean"],
            "curve_steps": steps, "curve_seconds": run_seconds(run, steps),
            "curve_success_rate": [r["success_rate"] for r in curve],
            "curve_return": [r["return_mean"] for r in curve]}


def score_baselines(names: Sequence[str], env_id: str, task: str, episodes: int, seed: int,
                    test_episodes: int = TEST_EPISODES) -> dict[str, Any]:
    """Success rate and return of model-based `names` (``lqr``, ``mpc``, ...) on the
    validation and the evaluation episodes, for the curves' and the table's reference."""
    from agents.evaluate import evaluate, parse_policy

    out: dict[str, Any] = {name: {} for name in names}
    for part, n, first in (("validation", episodes, seed), ("test", test_episodes, TEST_SEED)):
        results, _ = evaluate([parse_policy(name) for name in names], env_id, task, n, first,
                              verbose=False)
        for name, entry in zip(names, results["policies"].values(), strict=True):
            summary = entry["summary"]
            out[name][part] = {"success_rate": summary["success_rate"],
                               "return": summary["return_mean"],
                               "rms_tip_deflection": summary["rms_tip_deflection_mean"]}
    return out


def _interval(scores: dict[str, np.ndarray], func: Any) -> tuple[dict, dict]:
    from rliable import library as rly

    return rly.get_interval_estimates(scores, func, reps=REPS,
                                      random_state=np.random.RandomState(0))


def aggregate(groups: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """IQM and 95 % intervals of each group's test success rate and return (one task)."""
    from rliable import metrics

    def iqm(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x)])

    out: dict[str, Any] = {}
    for key in ("test_success_rate", "test_return", "test_rms_tip_deflection"):
        scores = {name: np.array([[r[key]] for r in runs]) for name, runs in groups.items()}
        point, ci = _interval(scores, iqm)
        for name in groups:
            out.setdefault(name, {"runs": len(groups[name])})[key] = {
                "iqm": float(point[name][0]), "ci95": [float(v) for v in ci[name][:, 0]],
                "per_run": [float(v) for v in scores[name][:, 0]]}
    return out


def _curves(groups: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Mean and 95 % bootstrap interval over runs of the validation curves, on the
    checkpoint steps every run of a group has."""
    curves = {}
    for name, runs in groups.items():
        common = sorted(set.intersection(*(set(r["curve_steps"]) for r in runs)))
        if not common:
            continue
        entry = {"steps": common}
        for key in ("curve_success_rate", "curve_return", "curve_seconds"):
            table = [[r[key][r["curve_steps"].index(s)] for s in common] for r in runs]
            if key == "curve_seconds":  # mean over the runs that recorded it, else None
                columns = ([t for t in col if t is not None] for col in zip(*table, strict=True))
                entry["seconds"] = [float(np.mean(c)) if c else None for c in columns]
                continue
            rows = np.array(table, dtype=float)
            point, ci = _interval({name: rows}, lambda x: np.mean(x, axis=0))
            entry[key[len("curve_"):]] = {"mean": point[name].tolist(),
                                          "ci95": ci[name].tolist()}
        curves[name] = entry
    return curves


def plot_curves(curves: dict[str, Any], path: str, title: str,
                baselines: dict[str, Any] | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharey="row")
    for name, c in curves.items():
        minutes = np.array([np.nan if t is None else t / 60.0 for t in c["seconds"]])
        for col, x in enumerate((np.array(c["steps"]), minutes)):
            for row, key in enumerate(("success_rate", "return")):
                ax = axes[row, col]
                ax.plot(x, c[key]["mean"], label=name)
                ax.fill_between(x, c[key]["ci95"][0], c[key]["ci95"][1], alpha=0.25)
    for name, b in (baselines or {}).items():
        for row, key in enumerate(("success_rate", "return")):
            for ax in axes[row]:
                ax.axhline(b["validation"][key], ls="--", color="k", lw=1, label=name)
    axes[0, 0].set_ylabel("validation success rate")
    axes[1, 0].set_ylabel("validation return")
    axes[1, 0].set_xlabel("training steps")
    axes[1, 1].set_xlabel("wall-clock [min]")
    axes[0, 0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_profile(groups: dict[str, list[dict[str, Any]]], path: str) -> None:
    """rliable's performance profile of the test success rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly
    from rliable import plot_utils

    taus = np.linspace(0.0, 1.0, 41)
    scores = {name: np.array([[r["test_success_rate"]] for r in runs])
              for name, runs in groups.items()}
    profiles, cis = rly.create_performance_profile(scores, taus, reps=REPS)
    fig, ax = plt.subplots(figsize=(6, 4))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax,
                                         xlabel=r"test success rate $\tau$",
                                         ylabel=r"fraction of runs with success $> \tau$")
    ax.legend(list(groups))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(summary: dict[str, Any], baselines: dict[str, Any] | None = None) -> str:
    lines = ["| Group | Runs | Success IQM [95 % CI] | Return IQM [95 % CI] | "
             "RMS tip deflection IQM [mm] | Success per run |",
             "|---|---|---|---|---|---|"]
    for name, s in summary.items():
        succ, ret, rms = (s["test_success_rate"], s["test_return"],
                          s["test_rms_tip_deflection"])
        lines.append(
            f"| `{name}` | {s['runs']} | {succ['iqm']:.2f} [{succ['ci95'][0]:.2f}, "
            f"{succ['ci95'][1]:.2f}] | {ret['iqm']:.2f} [{ret['ci95'][0]:.2f}, "
            f"{ret['ci95'][1]:.2f}] | {1e3 * rms['iqm']:.3f} | "
            f"{', '.join(f'{v:.2f}' for v in succ['per_run'])} |")
    for name, b in (baselines or {}).items():
        t = b["test"]
        lines.append(f"| `{name}` (baseline) | - | {t['success_rate']:.2f} | {t['return']:.2f} | "
                     f"{1e3 * t['rms_tip_deflection']:.3f} | - |")
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(prog="python -m agents.seeds",
                                description="Aggregate training runs over seeds with rliable: "
                                            "IQM and 95 % intervals of the test success and "
                                            "return, performance profiles, learning curves.")
    parser.add_argument("--group", action="append", required=True, metavar="NAME=RUN,RUN",
                        help="a configuration's runs, one per seed (repeatable)")
    parser.add_argument("--task", choices=("reach", "suppress"), default=None,
                        help="task (default: the runs')")
    parser.add_argument("--episodes", type=int, default=50, help="validation episodes")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of validation episode 0 (default 5000)")
    parser.add_argument("--baseline", action="append", default=[], metavar="POLICY",
                        help="a model-based policy of agents.evaluate (lqr, mpc, ...) to "
                             "score on the same episodes, for reference (repeatable)")
    parser.add_argument("--test-episodes", type=int, default=TEST_EPISODES,
                        help="evaluation episodes from seed 1000 (default %(default)s)")
    parser.add_argument("--out", required=True, metavar="DIR")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from agents.evaluate import UserError, parse_policy
    from agents.select_checkpoint import VALIDATION_SEED, run_settings

    args = build_parser().parse_args(argv)
    seed = VALIDATION_SEED if args.seed is None else args.seed
    groups: dict[str, list[str]] = {}
    try:
        if min(args.episodes, args.test_episodes) < 1:
            raise UserError("--episodes and --test-episodes must be >= 1")
        for name in args.baseline:
            parse_policy(name)  # an unknown name fails before any evaluation
        for text in args.group:
            name, sep, runs = text.partition("=")
            if not sep or not name or not runs:
                raise UserError(f"--group must be NAME=RUN[,RUN...], got {text!r}")
            groups[name] = runs.split(",")
            for run in groups[name]:
                run_settings(run)  # a folder that is not a run fails before any evaluation
        scored = {name: [score_run(run, os.path.join(args.out, name,
                                                     os.path.basename(os.path.normpath(run))),
                                   args.task, args.episodes, seed, args.test_episodes)
                           for run in runs]
                  for name, runs in groups.items()}
        first = next(iter(scored.values()))[0]
        task = first["task"]
        baselines = score_baselines(args.baseline, first["env_id"], task, args.episodes, seed,
                                    args.test_episodes) if args.baseline else {}
    except UserError as exc:
        print(f"python -m agents.seeds: error: {exc}", file=sys.stderr)
        return 2
    summary = aggregate(scored)
    curves = _curves(scored)
    os.makedirs(args.out, exist_ok=True)
    record = {"task": task, "validation": {"episodes": args.episodes, "seed": seed},
              "test": {"episodes": args.test_episodes, "seed": TEST_SEED}, "summary": summary,
              "baselines": baselines, "curves": curves, "runs": scored}
    with open(os.path.join(args.out, "seeds.json"), "w", encoding="utf-8") as stream:
        json.dump(record, stream, indent=2)
        stream.write("\n")
    table = markdown(summary, baselines)
    with open(os.path.join(args.out, "seeds.md"), "w", encoding="utf-8") as stream:
        stream.write(table)
    plot_curves(curves, os.path.join(args.out, "curves.png"),
                f"{task}: mean and 95 % bootstrap interval over seeds", baselines)
    plot_profile(scored, os.path.join(args.out, "profile.png"))
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
