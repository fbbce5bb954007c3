"""Reports of an evaluation (:func:`agents.evaluate.evaluate`): the Markdown tables of
``results.md`` and the plots ``episode.png`` and ``metrics.png``."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["METRICS", "PAIRED_METRICS", "markdown_table", "paired_differences",
           "paired_table", "plot_episode", "plot_metrics", "return_terms_table",
           "write_markdown"]

#: Per-episode metrics summarised as mean and std: (key, label, unit, scale for the table).
METRICS = (
    ("return", "Return", "", 1.0),
    ("success", "Success", "", 1.0),
    ("settling_time", "Settling time", "s", 1.0),
    ("rms_tip_deflection", "RMS tip deflection", "mm", 1e3),
    ("peak_tip_deflection", "Peak tip deflection", "mm", 1e3),
    ("peak_twist", "Peak twist", "mrad", 1e3),
    ("peak_ob_error", "Peak OB error", "mm", 1e3),
    ("rms_torque", "RMS torque", "N m", 1.0),
)



#: Metrics compared episode by episode against the first policy: (key, label, scale).
PAIRED_METRICS = (("success", "Success", 1.0), ("return", "Return", 1.0),
                  ("rms_tip_deflection", "RMS tip deflection [mm]", 1e3))


def paired_differences(results: dict[str, Any], confidence: float = 0.95,
                       n_resamples: int = 9999) -> dict[str, dict[str, dict[str, float]]]:
    """Every policy after the first minus the first, episode by episode (the episodes are the
    same seeds): ``{label: {metric: {"mean", "low", "high", "wins", "losses", "p"}}}`` with
    the mean difference, its `confidence` interval (``scipy.stats.bootstrap``, BCa,
    resampling episodes; a point when every episode's difference is the same), the episodes
    where the policy is better / worse than the first (for the RMS tip deflection: lower /
    higher) and the two-sided p-value of the exact sign test on those episodes
    (``scipy.stats.binomtest``; for success, the exact McNemar test).

    A paired interval is much narrower than the two unpaired ones: both policies meet the
    same hard and easy episodes, so the episode-to-episode spread cancels. Read the sign
    test where few episodes differ: 3 wins and 0 losses in success give a bootstrap
    interval above zero but p = 0.25."""
    from scipy.stats import binomtest, bootstrap

    entries = list(results["policies"].items())
    if len(entries) < 2:
        return {}
    _, first = entries[0]
    out: dict[str, dict[str, dict[str, float]]] = {}
    for label, entry in entries[1:]:
        out[label] = {}
        for key, _, _ in PAIRED_METRICS:
            diff = np.array([float(b[key]) - float(a[key]) for a, b in
                             zip(first["episodes"], entry["episodes"], strict=True)])
            mean = float(diff.mean())
            low = high = mean  # every episode's difference the same: a point
            for method in ("BCa", "percentile") if np.ptp(diff) > 0.0 else ():
                ci = bootstrap((diff,), np.mean, confidence_level=confidence,
                               n_resamples=n_resamples, method=method,
                               random_state=np.random.default_rng(0)).confidence_interval
                low, high = float(ci.low), float(ci.high)
                if np.isfinite(low) and np.isfinite(high):
                    break  # else BCa is undefined here: the percentile interval
            better = -diff if key == "rms_tip_deflection" else diff
            wins, losses = int(np.sum(better > 0)), int(np.sum(better < 0))
            p = binomtest(wins, wins + losses).pvalue if wins + losses else 1.0
            out[label][key] = {"mean": mean, "low": low, "high": high, "wins": wins,
                               "losses": losses, "p": float(p)}
    return out


def paired_table(results: dict[str, Any], paired: dict[str, Any]) -> str:
    """:func:`paired_differences` as a Markdown table: mean [interval] (better/worse
    episodes, sign-test p)."""
    reference = next(iter(results["policies"]))
    head = ["Policy"] + [f"{label} - `{reference}`" for _, label, _ in PAIRED_METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, metrics in paired.items():
        cells = [f"`{label}`"]
        for key, _, scale in PAIRED_METRICS:
            d = metrics[key]
            digits = 3 if key != "return" else 2
            cells.append(f"{scale * d['mean']:+.{digits}f} [{scale * d['low']:+.{digits}f}, "
                         f"{scale * d['high']:+.{digits}f}] ({d['wins']}/{d['losses']}, "
                         f"p {d['p']:.2g})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _cell(summary: dict[str, Any], key: str, scale: float) -> str:
    mean, std = summary.get(f"{key}_mean"), summary.get(f"{key}_std")
    if mean is None:
        return "n/a"
    if key == "success":
        return f"{mean:.2f}"
    digits = 2 if abs(mean * scale) >= 1 or mean == 0 else 3
    return f"{mean * scale:.{digits}f} ± {std * scale:.{digits}f}"


def _time_cell(timing: dict[str, Any]) -> str:
    if timing.get("action_time_median_ms") is None:
        return "n/a"
    text = f"{timing['action_time_median_ms']:.3g} (p99 {timing['action_time_p99_ms']:.3g})"
    if timing.get("fallbacks"):
        text += f", {timing['fallbacks']} fallbacks"
    return text


def markdown_table(results: dict[str, Any]) -> str:
    """The summary as a Markdown table (mean ± std over episodes)."""
    head = ["Policy"] + [f"{label} [{unit}]" if unit else label
                         for _, label, unit, _ in METRICS] + ["Terminated", "Length",
                                                              "Time/action [ms]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, entry in results["policies"].items():
        s = entry["summary"]
        cells = [f"`{label}`"] + [_cell(s, key, scale) for key, _, _, scale in METRICS]
        if s["settled_episodes"] < s["episodes"] and s["settled_episodes"] > 0:
            cells[3] += f" ({s['settled_episodes']}/{s['episodes']})"
        cells += [f"{s['terminated_rate']:.2f}", f"{s['length_mean']:.0f}",
                  _time_cell(entry.get("timing", {}))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def return_terms_table(results: dict[str, Any]) -> str:
    """The mean return of each policy split by reward term, as a Markdown table."""
    rows = [(label, entry["summary"]["return_terms_mean"])
            for label, entry in results["policies"].items()]
    keys = list(rows[0][1]) if rows else []
    lines = ["| Policy | " + " | ".join(keys) + " | Return |", "|" + "---|" * (len(keys) + 2)]
    for label, terms in rows:
        cells = [f"{terms[key]:.2f}" for key in keys] + [f"{sum(terms.values()):.2f}"]
        lines.append(f"| `{label}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_markdown(results: dict[str, Any], path: str) -> None:
    text = (f"# {results['env_id']} evaluation: task `{results['task']}`\n\n"
            f"{results['episodes']} episodes, seeds {results['seed']} to "
            f"{results['seed'] + results['episodes'] - 1}, "
            f"{results['max_episode_steps']} steps of {results['control_period']} s"
            + (f", on the arm of `{results['plant_config']}`" if results.get("plant_config")
               else "")
            + (", SB3 agents' inputs " + ", ".join(f"`{name}`" for name in
                                                  results["held_observations"])
               + " held at 0" if results.get("held_observations") else "") + ".\n"
            "Mean ± std over episodes; settling time over the episodes that end in success "
            "(their count in parentheses when not all do); Terminated: share of episodes "
            "ended by the env's validity limits; Length: mean steps; Time/action: median "
            "and 99th percentile (per arm for MPC, amortised over the batch for the other "
            "policies).\n\n"
            + markdown_table(results) + "\n\n"
            "Mean return by reward term (`info[\"reward_<term>\"]` summed over the episode):\n\n"
            + return_terms_table(results) + "\n")
    if results.get("paired"):
        text += ("\nEach policy minus the first, episode by episode: mean difference, "
                 f"{100 * results.get('paired_confidence', 0.95):.0f} % bootstrap interval "
                 "over episodes (BCa), the episodes it is better / worse on (for the RMS "
                 "tip deflection, lower is better) and the exact sign test's p-value on "
                 "them:\n\n"
                 + paired_table(results, results["paired"]) + "\n")
    with open(path, "w", encoding="utf-8") as stream:
        stream.write(text)


def plot_episode(traces: dict[str, dict[str, np.ndarray]], path: str, title: str) -> None:
    """Tip error, tip deflection, link twists and joint torques of one shared episode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    for label, tr in traces.items():
        t = tr["time"]
        if t.size == 0:
            continue
        axes[0].plot(t, 1e3 * tr["tip_error"], label=label)
        axes[1].plot(t, 1e3 * tr["tip_deflection"], label=label)
        axes[2].plot(t, 1e3 * np.max(np.abs(tr["twist"]), axis=1), label=label)
        axes[3].plot(t, tr["torque"][:, 0], label=label)
        axes[4].plot(t, tr["torque"][:, 1], label=label)
    names = ["tip error [mm]", "tip deflection\n(dynamic) [mm]", "|twist| (dynamic)\n[mrad]",
             "torque 1 [N m]", "torque 2 [N m]"]
    for ax, name in zip(axes, names, strict=True):
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0].set_yscale("log")
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(loc="upper right", fontsize="small", ncol=3)
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_metrics(results: dict[str, Any], path: str) -> None:
    """Bar charts of every metric (mean with std error bars), one bar per policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(results["policies"])
    fig, axes = plt.subplots(2, 4, figsize=(13, 6))
    for ax, (key, name, unit, scale) in zip(axes.ravel(), METRICS, strict=True):
        means, stds = [], []
        for label in labels:
            s = results["policies"][label]["summary"]
            mean, std = s[f"{key}_mean"], s[f"{key}_std"]
            means.append(np.nan if mean is None else mean * scale)
            stds.append(0.0 if std is None else std * scale)
        ax.bar(range(len(labels)), means, yerr=stds, capsize=3,
               color=[f"C{i}" for i in range(len(labels))])
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize="small")
        ax.set_title(f"{name} [{unit}]" if unit else name, fontsize="medium")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"{results['env_id']} ({results['task']}), {results['episodes']} episodes")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
