"""Train an SB3 agent on a FlexArm environment through rl_zoo3, on the natively batched env.

Usage::

    python -m agents.train --algo ppo --timesteps 200000 --seed 0 --out runs/ppo \\
        [--resume | --force] [--hyperparams KEY=VALUE ...] [--residual lqr]
    python -m agents.train --algo sac --timesteps 50000 --out runs/tune -optimize \\
        --storage sqlite:///sac.db --study-name sac-reach --n-trials 20

rl_zoo3's ``ExperimentManager`` does the work: the zoo hyperparameter file keyed by env id
(``configs/<algo>.yaml``, else zoo's own), schedules, ``VecNormalize``, evaluation,
checkpoints, continuing a trained agent, and Optuna (``-optimize``, ``--storage``,
``--n-jobs``, ...), for every zoo algorithm with Box actions (``tqc`` and ``ppo_lstm`` from
sb3-contrib). :class:`FlexArmExperiment` adds what zoo lacks: the natively batched env through
:class:`flexarm_env.envs.sb3.FlexArmSB3VecEnv` (``--vec-env dummy``: zoo's ``DummyVecEnv``),
``--residual lqr`` (:mod:`agents.residual`), TensorBoard ``reward_terms/*``, a resume that
carries the step count on, the run folder below, and for Optuna a trial value that counts
successes before return (``agents.zoo_experiment.tuning_score``) and a search space with
``log_std_init`` and the residual's scale. Hyperparameter files, tuning and the run
folder are described in ``docs/training.md``.

Run folder ``--out``: ``config.yaml`` (the resolved run, written before training),
``model.zip`` and ``vecnormalize.pkl`` (final, also on Ctrl-C), ``replay_buffer.pkl``
(off-policy), ``best_model.zip`` and ``best_vecnormalize.pkl`` with ``evaluations.npz``,
``checkpoints/``, ``tb/``, ``train_<steps>.monitor.csv`` (episodes, for zoo's plots), and
zoo's own record ``<env id>/`` with ``<env id>.zip`` (links to the final model), which
``rl_zoo3.enjoy`` reads; ``python -m agents.evaluate --policy ppo:<folder>`` (or ``sac:``)
loads it. A folder holding a run is not overwritten without ``--force``;
``--resume`` continues it to the total ``--timesteps``; Ctrl-C or SIGTERM saves and exits
with 130.

Seeds: ``--seed`` (random when omitted; printed and saved) goes to ``set_random_seed`` and the
model; training env ``i`` is seeded ``seed + steps done + i``. Every evaluation replays the
same ``--eval-episodes`` episodes (one evaluation env each), env ``i`` seeded
``seed + 10000 + i``; with ``-optimize``, ``5000 + i`` whatever the worker's seed (the
validation episodes of ``agents.select_checkpoint``), so all trials are scored alike.
"""

from __future__ import annotations

import argparse
import functools
import os
import shlex
import signal
import sys
from collections.abc import Sequence
from typing import Any

from agents.cliutils import OneLineErrorParser
from agents.run_folder import DISCRETE_ONLY, RunPaths, TrainingError

__all__ = ["FlexArmExperiment", "RunPaths", "TrainingError",  # noqa: F822 (lazy, see end)
           "build_parser", "config_file", "main"]

def config_file(algo: str) -> str:
    """``configs/<algo>.yaml`` if there is one, else rl_zoo3's own ``hyperparams/<algo>.yml``."""
    from flexarm_env.config import CONFIG_DIR

    ours = os.path.join(str(CONFIG_DIR), f"{algo}.yaml")
    if os.path.isfile(ours):
        return ours
    import rl_zoo3

    return os.path.join(os.path.dirname(rl_zoo3.__file__), "hyperparams", f"{algo}.yml")


def parse_assignments(items: Sequence[str] | None, flag: str) -> dict[str, Any]:
    """``KEY=VALUE`` strings to a dict, each value parsed as YAML (``1e-3``, ``[64, 64]``)."""
    import yaml

    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise TrainingError(f"{flag} entries must be KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise TrainingError(f"{flag} {key.strip()}: cannot parse value {value!r}") from None
    return out


@functools.cache
def _experiment_class() -> type:
    from agents.zoo_experiment import FlexArmExperiment

    return FlexArmExperiment


def __getattr__(name: str) -> Any:
    # FlexArmExperiment subclasses rl_zoo3's ExperimentManager (torch, SB3, optuna): built on
    # first use, so that importing this module stays cheap.
    if name == "FlexArmExperiment":
        return _experiment_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

#: rl_zoo3's Optuna options, passed on as they are (``--help`` lists them).
_ZOO_OPTIONS = (
    (("-optimize", "--optimize-hyperparameters"), {"action": "store_true",
                                                   "help": "run an Optuna study"}),
    (("--storage",), {"help": "study storage shared by workers: sqlite:///FILE, a FILE.log "
                              "journal, or an RDB URL"}),
    (("--study-name",), {"help": "the study the workers share"}),
    (("--n-trials",), {"type": int, "default": 500, "help": "trials of this worker"}),
    (("--max-total-trials",), {"type": int, "help": "trials of the study, all workers"}),
    (("--n-jobs",), {"type": int, "default": 1, "help": "threads of this worker"}),
    (("--sampler",), {"choices": ("random", "tpe", "auto"), "default": "tpe"}),
    (("--pruner",), {"choices": ("halving", "median", "none"), "default": "median"}),
    (("--n-startup-trials",), {"type": int, "default": 10}),
    (("--n-evaluations",), {"type": int, "help": "evaluations a trial (pruning points)"}),
    (("--optimization-log-path",), {"help": "each trial's evaluations and best model"}),
    (("--trial-id",), {"type": int, "help": "train with this trial's hyperparameters"}),
    (("--no-optim-plots",), {"action": "store_true"}),
)


#: The options of :data:`_ZOO_OPTIONS` that go to ``ExperimentManager`` under their own name.
_ZOO_PASSED = ("storage", "study_name", "n_trials", "max_total_trials", "n_jobs", "sampler",
               "pruner", "optimization_log_path", "n_startup_trials", "n_evaluations",
               "trial_id", "no_optim_plots")


def build_parser() -> argparse.ArgumentParser:
    from rl_zoo3.utils import ALGOS

    from agents.residual import RESIDUALS

    parser = OneLineErrorParser(
        prog="python -m agents.train", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Train an SB3 or sb3-contrib agent on a FlexArm env through rl_zoo3, on "
                    "the batched env (hyperparameters: configs/<algo>.yaml).",
        epilog="examples: python -m agents.train --algo ppo --timesteps 200000 --seed 0 "
               "--out runs/ppo\n          python -m agents.train --out runs/ppo --resume "
               "--timesteps 400000\n          python -m agents.train --algo sac --out "
               "runs/tune -optimize --storage sqlite:///sac.db --study-name sac-reach")
    add = parser.add_argument
    add("--algo", choices=sorted(set(ALGOS) - set(DISCRETE_ONLY)),
        help="algorithm (required unless --resume)")
    add("--env", default="FlexArm2BT-v0", help="env id (default %(default)s)")
    add("--timesteps", type=int, help="total timesteps (with -optimize: a trial's; default: "
                                      "the config's n_timesteps)")
    add("--seed", type=int, help="random seed (default: drawn, printed and saved)")
    add("--n-envs", type=int, help="parallel envs (default: the config's n_envs)")
    add("--out", required=True, metavar="DIR", help="run folder")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--resume", action="store_true", help="continue the run in --out")
    group.add_argument("--force", action="store_true", help="overwrite a run in --out")
    add("--init-from", metavar="DIR",
        help="start a new run from the model in DIR (a run's or agents.distill's) with its "
             "normalisation, frame stack and residual; its step count starts at 0")
    add("--hyperparams", nargs="+", metavar="KEY=VALUE",
        help="override hyperparameters (YAML values: 1e-3, [64, 64], 'dict(net_arch=[64])')")
    add("--env-kwargs", nargs="+", metavar="KEY=VALUE",
        help="env keyword arguments (task=suppress); they replace the config's env_kwargs")
    add("--hyperparams-file", metavar="YAML", help="zoo file (default configs/<algo>.yaml)")
    add("--vec-env", choices=("native", "dummy"), default="native",
        help="native: the batched env's SB3 adapter; dummy: DummyVecEnv of single envs")
    add("--residual", choices=RESIDUALS, help="learn a residual on this controller's action")
    add("--residual-scale", type=float, default=1.0, help="multiplier of the residual action")
    add("--residual-fade", type=float, metavar="RAD",
        help="fade the residual out (quadratically) below this joint-angle error to the target "
             "(default: the residual acts everywhere)")
    add("--eval-freq", type=int, default=20_000, help="timesteps between evaluations (0: off)")
    add("--eval-episodes", type=int, default=8, help="episodes an evaluation")
    add("--checkpoint-freq", type=int, default=50_000,
        help="timesteps between checkpoints (0: off)")
    add("--save-replay-buffer", action=argparse.BooleanOptionalAction, default=True,
        help="off-policy algorithms: save the replay buffer with the model")
    add("--torch-threads", type=int, default=1, help="torch threads (0: torch's default)")
    add("--device", default="cpu", help="torch device (default %(default)s)")
    add("--no-progress", action="store_true", help="no progress bar")
    zoo = parser.add_argument_group("hyperparameter optimisation (rl_zoo3's, Optuna)")
    for flags, kwargs in _ZOO_OPTIONS:
        zoo.add_argument(*flags, **kwargs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        return _main(args, argv)
    except TrainingError as exc:
        print(f"python -m agents.train: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def _run_settings(args: argparse.Namespace, paths: RunPaths) -> dict[str, Any]:
    """The run's settings: from the command line, or the saved run for ``--resume``."""
    import numpy as np
    import yaml

    if args.resume:
        if not (os.path.isfile(paths.config) and os.path.isfile(paths.model)):
            raise TrainingError(f"--resume: {args.out} holds no run to resume (needs "
                                "config.yaml and model.zip)")
        with open(paths.config, encoding="utf-8") as stream:
            saved = yaml.safe_load(stream)
        if not (isinstance(saved, dict) and "algo" in saved
                and "n_timesteps" in (saved.get("hyperparams") or {})):
            raise TrainingError(f"--resume: {paths.config} is not a run configuration of "
                                "this version of agents.train")
        if args.algo not in (None, saved["algo"]):
            raise TrainingError(f"--resume: the run in {args.out} is {saved['algo']}, not "
                                f"{args.algo}")
        return saved
    if args.algo is None:
        raise TrainingError("--algo is required unless --resume is given")
    for flag, value in (("--residual-scale", args.residual_scale),
                        ("--residual-fade", args.residual_fade)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise TrainingError(f"{flag} must be a positive number, got {value}")
    if args.residual_fade is not None and not args.residual:
        raise TrainingError("--residual-fade needs --residual")
    custom = parse_assignments(args.hyperparams, "--hyperparams")
    init = _initial_model(args, custom) if args.init_from else {}
    if args.n_envs is not None:
        custom["n_envs"] = args.n_envs
    seed = args.seed if args.seed is not None else int(
        np.random.SeedSequence().entropy % (2**31))
    return {"algo": args.algo, "env_id": args.env, "seed": int(seed), "vec_env": args.vec_env,
            "residual": args.residual, "residual_scale": args.residual_scale,
            "residual_fade": args.residual_fade,
            "eval_freq": args.eval_freq, "eval_episodes": args.eval_episodes,
            "checkpoint_freq": args.checkpoint_freq,
            "save_replay_buffer": args.save_replay_buffer,
            "hyperparams_file": args.hyperparams_file or config_file(args.algo),
            "custom": custom or None,
            "env_kwargs": parse_assignments(args.env_kwargs, "--env-kwargs"), **init}


def _initial_model(args: argparse.Namespace, custom: dict[str, Any]) -> dict[str, Any]:
    """``--init-from``: the model and statistics to start from, checked against the run (same
    residual; its frame stack, which goes into `custom`)."""
    from rl_zoo3.utils import ALGOS

    from agents.evaluate import (
        PolicySpec,
        UserError,
        resolve_model,
        saved_frame_stack,
        saved_residual,
    )

    try:
        model, statistics = resolve_model(PolicySpec(args.algo, args.init_from,
                                                     f"--init-from {args.init_from}"))
        frame_stack = saved_frame_stack(model, args.env)
        residual = saved_residual(model)
    except UserError as exc:
        raise TrainingError(str(exc)) from None
    try:
        ALGOS[args.algo].load(model, device="cpu")
    except Exception as exc:  # a zip of another algorithm, or not a model at all
        raise TrainingError(f"--init-from {args.init_from}: {model} is not a "
                            f"{args.algo.upper()} model ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    ours = (args.residual, args.residual_scale if args.residual else 1.0, args.residual_fade)
    if residual != ours:
        def says(r: tuple) -> str:
            return "no residual" if r[0] is None else (
                f"--residual {r[0]} --residual-scale {r[1]}"
                + (f" --residual-fade {r[2]}" if r[2] is not None else ""))
        raise TrainingError(f"--init-from {args.init_from} was trained with {says(residual)}; "
                            f"this run has {says(ours)}")
    if custom.setdefault("frame_stack", frame_stack) != frame_stack:
        raise TrainingError(f"--init-from {args.init_from} sees {frame_stack} stacked "
                            f"observations, not frame_stack={custom['frame_stack']}")
    if frame_stack == 1:
        del custom["frame_stack"]
    return {"init_from": os.path.abspath(args.init_from), "init_model": model,
            "init_vecnormalize": statistics}


def _main(args: argparse.Namespace, argv: list[str]) -> int:
    import gymnasium as gym
    import torch
    import yaml
    from rl_zoo3.utils import ALGOS
    from stable_baselines3.common.utils import set_random_seed

    import flexarm_env

    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise TrainingError(f"--out {args.out} exists and is not a folder")
    if args.env not in gym.registry:
        raise TrainingError(f"unknown env id {args.env!r} (FlexArm ids: "
                            f"{', '.join(flexarm_env.ENV_IDS)})")
    if args.resume and args.init_from:
        raise TrainingError("--init-from starts a new run; --resume continues the run in --out")
    if args.optimize_hyperparameters and args.init_from:
        raise TrainingError("--init-from starts one run; it does not combine with -optimize")
    run = _run_settings(args, RunPaths(args.out, args.env))
    paths = RunPaths(args.out, run["env_id"])
    optimize = args.optimize_hyperparameters
    if not (args.resume or optimize or args.force) and paths.holds_run():
        raise TrainingError(f"{args.out} already holds a run; pass --resume to continue it "
                            "or --force to overwrite it")
    # SIGTERM (a session or job scheduler ending) saves like Ctrl-C.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    if args.torch_threads > 0:
        torch.set_num_threads(args.torch_threads)
    set_random_seed(run["seed"])
    done = int(ALGOS[run["algo"]].load(paths.model, device="cpu").num_timesteps
               ) if args.resume else 0
    timesteps = args.timesteps or (run["n_timesteps"] if args.resume else 0)
    warm = bool(run.get("init_model")) and not args.resume
    experiment = _experiment_class()(
        args, out=args.out, vec_env=run["vec_env"], residual=run["residual"],
        warm_start=warm, start_vecnormalize=run.get("init_vecnormalize"),
        residual_scale=run["residual_scale"], residual_fade=run.get("residual_fade"),
        seed_shift=done,
        saved_hyperparams=run["hyperparams"] if args.resume else None,
        clear=args.force and not optimize, algo=run["algo"], env_id=run["env_id"],
        tensorboard_log=paths.tensorboard, n_timesteps=int(timesteps),
        eval_freq=run["eval_freq"], n_eval_episodes=run["eval_episodes"],
        n_eval_envs=run["eval_episodes"], save_freq=run["checkpoint_freq"],
        hyperparams=None if args.resume else run["custom"], env_kwargs=run["env_kwargs"],
        trained_agent=paths.model if args.resume else (run.get("init_model") or ""),
        optimize_hyperparameters=optimize,
        seed=run["seed"], save_replay_buffer=run["save_replay_buffer"], device=args.device,
        config=run["hyperparams_file"], show_progress=not args.no_progress,
        **{name: getattr(args, name) for name in _ZOO_PASSED})
    setup = experiment.setup_experiment()
    if setup is None:
        experiment.hyperparameters_optimization()
        return 0
    model, saved_hyperparams = setup
    record = {key: run.get(key) for key in (
        "algo", "env_id", "seed", "vec_env", "residual", "residual_scale", "residual_fade",
        "eval_freq",
        "eval_episodes", "checkpoint_freq", "save_replay_buffer", "hyperparams_file",
        "init_from")}
    record.update(residual_scale=experiment.residual_scale,  # a --trial-id may set it
                  env_kwargs=dict(experiment.env_kwargs), n_envs=experiment.n_envs,
                  n_timesteps=experiment.n_timesteps, hyperparams=dict(saved_hyperparams),
                  versions=_versions(), commands=[*run.get("commands", []), " ".join(
                      ["python -m agents.train", *map(shlex.quote, argv)])])
    with open(paths.config, "w", encoding="utf-8") as stream:
        yaml.safe_dump(record, stream, sort_keys=False)
    residual = f" residual on {run['residual']}" if run["residual"] else ""
    print(f"{run['algo'].upper()} on {run['env_id']} {record['env_kwargs'] or ''}{residual}: "
          f"seed {run['seed']}, {experiment.n_envs} envs ({run['vec_env']}), target "
          f"{experiment.n_timesteps} timesteps, run folder {args.out}", flush=True)
    experiment.learn(model)
    experiment.save_trained_model(model)
    model.get_env().close()
    if experiment.interrupted:
        print(f"\ninterrupted at {model.num_timesteps} timesteps; saved {paths.model} and its "
              "normalisation. Continue with --resume.", flush=True)
        return 130
    return 0


def _versions() -> dict[str, str]:
    import gymnasium
    import rl_zoo3
    import sb3_contrib
    import stable_baselines3
    import torch

    import flexarm_env

    return {"python": sys.version.split()[0], "flexarm_env": flexarm_env.__version__,
            "rl_zoo3": rl_zoo3.__version__, "stable_baselines3": stable_baselines3.__version__,
            "sb3_contrib": sb3_contrib.__version__, "gymnasium": str(gymnasium.__version__),
            "torch": str(torch.__version__)}


if __name__ == "__main__":
    sys.exit(main())
