"""``flexarm reproduce``: regenerate the paper's tables and figures from ``configs/``.

Writes ``report.json`` (the key numbers), ``table4.md``, ``fig16_18_peaks.md`` and one PNG an
item into ``--out``; ``docs/paper_reproduction.md`` discusses them beside the paper's numbers.
Each paper item is one function (:data:`ITEMS`, run in order); the spectrum analysis is
:mod:`flexarm_env.analysis.spectra`, the figures and tables
:mod:`flexarm_env.analysis.paper_figures`, and the paper's numbers
:mod:`flexarm_env.analysis.paper` (from a package data file).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from flexarm_env.config import CONFIG_DIR

DESCRIPTION = """\
Regenerate the paper's tables and figures (Table 4, Table 5 / Fig. 19-21, Fig. 3-5, Fig. 7-13
with the paper's decoupled load model beside the coupled one, Fig. 14-15, Fig. 14-18 on
paper_table3_consistent.yaml, Fig. 16-18 on the full FE model) from the configs in configs/,
into DIR: report.json with the key numbers, table4.md, fig16_18_peaks.md and PNG figures.
The full run takes a few minutes (the full-FE spectra most of it). --quick shortens every run
(under a minute; the full-FE runs last the paper's 0.1 s window) for tests; the figures are
then previews.
"""

#: Durations [s] and meshes of the runs: full and --quick.
PLAN = {
    False: {"t5": 4.5, "t5_el": 4, "t2": 1.0, "t2_el": 2, "vel": 1.0, "t3_el": 5, "path": 1.0,
            "fft": 1.0},
    True: {"t5": 1.2, "t5_el": 2, "t2": 0.4, "t2_el": 1, "vel": 0.1, "t3_el": 2, "path": 0.15,
           "fft": 0.1},
}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``reproduce`` subcommand to the ``flexarm`` parser."""
    parser = subparsers.add_parser(
        "reproduce", help="regenerate the paper's tables and figures",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", default="runs/reproduce",
                        help="output directory (default: runs/reproduce)")
    parser.add_argument("--quick", action="store_true", help="short runs (under a minute)")
    parser.add_argument("--force", action="store_true",
                        help="write into an existing non-empty DIR")
    parser.add_argument("--configs", metavar="DIR", default=str(CONFIG_DIR),
                        help="folder with the paper_table*.yaml configs")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.set_defaults(func=run)
    return parser


#: Output step of the full-FE runs of Fig. 16-18 [s] (4 kHz: the paper's 1 kHz window is every
#: 4th sample) and the highest frequency the spectra show [Hz].
FFT_DT = 2.5e-4
FFT_FMAX = 1000.0

def _modes_by_kind(cfg, elements: int, count: int = 3) -> dict[str, list[float]]:
    """Lowest ``count`` natural frequencies [Hz] of each kind, joints free (pinned),
    theta2 = 0, no gravity, full FE model of ``elements`` a link."""
    from flexarm_env.fem.modal import arm_modes

    res = arm_modes(cfg, "pinned", 0.0, elements_per_link=elements, count=40)
    out: dict[str, list[float]] = {}
    for f, label in zip(res.frequencies_hz, res.labels, strict=True):
        kind = label.split()[0]
        if kind != "rigid" and len(out.setdefault(kind, [])) < count:
            out[kind].append(float(f))
    return out


def _torsion_metrics(sc) -> dict[str, float]:
    """OB, static sag, out-of-plane range of tip B and the part of it link 1's twist makes."""
    import numpy as np

    from flexarm_env.analysis.paper_figures import twist_z
    from flexarm_env.analysis.run import energy_balance

    tb = sc.table
    z = tb["tipB_z"] - tb["tipB_z"][0]
    zt = twist_z(tb, sc.config.links[1].length)
    zr = float(np.ptp(z))
    out_of_plane = zr > 1e-9  # 1 nm: round-off grows to 1e-11 m in the planar runs
    return {
        "ob_min_m": float(tb["ob_flex"].min()),
        "ob_error_peak_m": float(np.abs(tb["ob_error"]).max()),
        "tip_z0_m": float(tb["tipB_z"][0]),
        "tip_z_range_m": zr,
        "twist1_range_rad": float(np.ptp(tb["twist1"])),
        "twist1_peak_rad": float(np.abs(tb["twist1"]).max()),
        "z_from_twist_range_m": float(np.ptp(zt)),
        # Shares of round-off mean nothing: None when the arm stays in its plane.
        "z_from_twist_share": float(np.ptp(zt) / zr) if out_of_plane else None,
        "z_twist_correlation": (float(np.corrcoef(z, zt)[0, 1])
                                if out_of_plane and np.ptp(zt) > 0 else None),
        "theta2_range_rad": float(np.ptp(tb["theta2"])),
        "theta2_start_end_rad": [float(tb["theta2"][0]), float(tb["theta2"][-1])],
        "theta2_min_max_rad": [float(tb["theta2"].min()), float(tb["theta2"].max())],
        # |twist1| peak in each 0.1 s of the run: how round-off grows in a planar run.
        "twist1_peak_per_0_1s_rad": [
            float(np.abs(tb["twist1"][(tb["t"] > t0 - 1e-9) & (tb["t"] < t0 + 0.1 + 1e-9)]).max())
            for t0 in np.arange(0.0, tb["t"][-1] - 1e-9, 0.1)],
        "energy_balance_relative": energy_balance(tb)["relative"],
        "wall_time_s": sc.trajectory.wall_time,
    }


def table4(configs: Path) -> dict[str, Any]:
    """Table 4: the Table 3 arm, joints locked, theta2 = 0, axial on (docs/table4.md)."""
    from flexarm_env.analysis import paper
    from flexarm_env.config import load_config
    from flexarm_env.fem.modal import arm_modes

    cfg = load_config(configs / "paper_table3.yaml")
    out: dict[str, Any] = {"joints": "locked", "theta2": 0.0, "axial": True}
    for n, count in ((1, 12), (5, 31), (20, 31)):
        res = arm_modes(cfg, "locked", 0.0, elements_per_link=n, count=count, axial=True)
        out[f"{n}_per_link"] = {"hz": [float(f) for f in res.frequencies_hz],
                                "labels": list(res.labels)}
    out["paper_2fe"] = list(paper.TABLE4_2FE_HZ)
    out["paper_10fe"] = list(paper.TABLE4_10FE_HZ)
    return out



class _Run:
    """What the items of one run share: the output folder, the configs, the plan, the report
    being filled, the files written, and the scenarios that a later item reuses."""

    def __init__(self, out: Path, configs: Path, quick: bool, quiet: bool):
        from flexarm_env.config import load_config

        self.out = out
        self.configs = configs
        self.cfgs = {k: load_config(configs / f"paper_{k}.yaml")
                     for k in ("table2", "table3", "table5")}
        self.plan = PLAN[bool(quick)]
        self.quiet = quiet
        self.report: dict[str, Any] = {"quick": bool(quick), "plan": self.plan}
        self.files: list[str] = []
        self.runs: dict[str, Any] = {}
        self.start = time.perf_counter()

    def say(self, msg: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.start:6.1f} s] {msg}", flush=True)

    def save(self, fig, name: str) -> None:
        from flexarm_env.analysis.paper_figures import save_png

        save_png(fig, self.out / name, self.files)

    def write(self, name: str, text: str) -> None:
        (self.out / name).write_text(text)
        self.files.append(name)


def table4_item(r: _Run) -> None:
    """Table 4: natural frequencies of the Table 3 arm beside the paper's."""
    from flexarm_env.analysis.paper_figures import table4_markdown

    t4 = table4(r.configs)
    r.report["table4"] = t4
    r.write("table4.md", table4_markdown(t4))


def table5_item(r: _Run) -> None:
    """Table 5 / Fig. 19-21: the torque pulse, the joint angles and the tip displacements."""
    import numpy as np

    from flexarm_env.analysis import paper, plots
    from flexarm_env.analysis.fft import amplitude_spectrum, find_peaks
    from flexarm_env.analysis.run import energy_balance, modal_frequencies, run_scenario
    from flexarm_env.dynamics import kinematics as kin
    from flexarm_env.fem.modal import arm_modes

    plan = r.plan
    c5 = r.cfgs["table5"]
    locked = arm_modes(c5, "locked", 0.0, count=2)
    sc5 = run_scenario(c5, plan["t5"], elements=plan["t5_el"], modes="reduced")
    tab = sc5.table
    t = tab["t"]
    q5 = sc5.trajectory.states[:, : sc5.model.nq]
    tip_a = kin.link_points(sc5.model, q5, 0, np.array([c5.links[0].length]))[:, 0, :]
    after = t > 1.0 + 1e-9
    vib_y = (tab["tipB_y"] - tab["tipB_rigid_y"])[after]
    f, amp = amplitude_spectrum(vib_y, float(t[1] - t[0]), detrend="linear", window="hann")
    ring = find_peaks(f, amp, count=1)
    modal5 = modal_frequencies(sc5.model, sc5.trajectory.states[np.flatnonzero(after)[0]])
    r.report["table5"] = {
        "locked_lowest_hz": [float(v) for v in locked.frequencies_hz],
        "paper_hz": list(paper.TABLE5_LOWEST_HZ), "cantilever_2m_hz": [1.98, 12.4],
        "free_joint_modes_hz": [float(v) for v in modal5[:4]],
        "ringing_after_torque_hz": ring[0].frequency if ring else None,
        "ringing_resolution_hz": float(f[1]) if len(f) > 1 else None,
        "theta_final": [float(tab["theta1"][-1]), float(tab["theta2"][-1])],
        "peak_tipB_minus_rigid_y_m": float(np.abs(tab["tipB_y"] - tab["tipB_rigid_y"]).max()),
        "energy_balance": energy_balance(tab),
        "wall_time_s": sc5.trajectory.wall_time,
    }
    r.save(plots.plot_joint_angles(t, tab["theta1"], tab["theta2"], title="Table 5 (Fig. 19)"),
           "fig19_joint_angles.png")
    fig = plots.plot_deflections(
        t, {"link 1 tip (A), global Y": tip_a[:, 1] - c5.links[0].length * np.sin(tab["theta1"]),
            "link 2 tip (B), global Y": tab["tipB_y"] - tab["tipB_rigid_y"]},
        title="Table 5 (Fig. 20-21): flexible minus rigid position")
    fig.axes[0].set_title("Table 5 (Fig. 20-21): tip displacement along global Y, "
                          "flexible minus rigid arm")
    r.save(fig, "fig20_21_tip_y.png")


def fig3_5_item(r: _Run) -> None:
    """Fig. 3-5: the Table 2 arm with full coupling and gravity, past the paper's failures."""
    import numpy as np

    from flexarm_env.analysis import paper, plots
    from flexarm_env.analysis.run import energy_balance, run_scenario

    plan = r.plan
    sc2 = run_scenario(r.cfgs["table2"], plan["t2"], elements=plan["t2_el"], modes="full",
                       method="Radau")
    tab2 = sc2.table
    r.report["fig3_5"] = {
        "duration_s": plan["t2"], "paper_failure_times_s": list(paper.FAILURE_TIMES_S),
        "completed": bool(np.isclose(tab2["t"][-1], plan["t2"])),
        "energy_balance": energy_balance(tab2), "wall_time_s": sc2.trajectory.wall_time,
        "nfev": sc2.trajectory.nfev,
        "peak_defl_m": [float(np.abs(tab2["defl1_inplane"]).max()),
                        float(np.abs(tab2["defl2_inplane"]).max())],
    }
    fig = plots.plot_deflections(tab2["t"], {"link 1": tab2["defl1_inplane"],
                                             "link 2": tab2["defl2_inplane"]},
                                 title="Table 2, full coupling and gravity (Fig. 3-5)")
    for tf in paper.FAILURE_TIMES_S:
        fig.axes[0].axvline(tf, color="k", ls=":", lw=0.8)
    fig.axes[0].text(paper.FAILURE_TIMES_S[1], fig.axes[0].get_ylim()[1], " paper's runs stop",
                     va="top", fontsize="small")
    r.save(fig, "fig3_5_deflections.png")
    r.save(plots.plot_energy(tab2["t"], tab2["energy_kinetic"], tab2["energy_potential"],
                             tab2["work_input"], tab2["work_damping"],
                             title="Table 2 (Fig. 3-5)"), "fig3_5_energy.png")


def fig7_13_item(r: _Run) -> None:
    """Fig. 7-13: tip B's velocities, the coupled model against the paper's decoupled one."""
    import numpy as np

    from flexarm_env.analysis import plots
    from flexarm_env.analysis.paper_figures import VEL_GRID, velocity_grid
    from flexarm_env.analysis.run import run_scenario
    from flexarm_env.dynamics.decoupled import DecoupledModel

    plan = r.plan
    vel: dict[str, Any] = {}
    for key, label, el_n, modes in (("table2", "bending only (Table 2)", plan["t2_el"], "full"),
                                    ("table3", "bending-torsion (Table 3)", plan["t3_el"],
                                     "reduced")):
        cfg = r.cfgs[key].replace(gravity=(0.0, 0.0, 0.0))
        sc = run_scenario(cfg, plan["vel"], elements=el_n, modes=modes)
        dec = DecoupledModel(sc.config).simulate(plan["vel"])
        dcol = dec.columns()
        tb = sc.table
        if key == "table2":
            names = ["tipB_vy"]
            fig = plots.figure(1, height=2.2)[0]
            ax = fig.axes[0]
            ax.plot(tb["t"], tb["tipB_vy"], label="coupled (this model)")
            ax.plot(dcol["t"], dcol["tipB_vy"], "--", label="decoupled load model (paper)")
            ax.set(xlabel="t [s]", ylabel="tipB_vy [m/s]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize="small")
            ax.set_title(f"tip B velocity, {label}, no gravity (Fig. 7-13)")
        else:
            names = [n for row in VEL_GRID for n in row]
            fig = velocity_grid(tb, dcol, label)
        r.save(fig, "fig7_tip_velocity.png" if key == "table2" else "fig8_13_tip_velocities.png")
        vel[key] = {
            "coupled_peak": {n: float(np.abs(tb[n]).max()) for n in names},
            "decoupled_peak": {n: float(np.abs(dcol[n]).max()) for n in names},
            "coupled_wall_s": sc.trajectory.wall_time, "decoupled_wall_s": dec.wall_time,
        }
    r.report["fig7_13"] = vel


#: The three Table 3 cases of Fig. 14-15; the last two come back in Fig. 14-18 and 16-18.
PAPER_CASE = "bending-torsion, gravity in plane (paper)"
HORIZONTAL_CASE = "bending-torsion, horizontal arm, gravity -Z, from static sag"


def fig14_15_item(r: _Run) -> None:
    """Fig. 14-15: |OB| and tip B's 3-D path of the Table 3 arm, bending only, bending-torsion
    with the paper's gravity, and the horizontal arm (reduced model)."""
    import numpy as np

    from flexarm_env.analysis import plots
    from flexarm_env.analysis.run import energy_balance, run_scenario

    plan = r.plan
    c3 = r.cfgs["table3"]
    cases = {
        "bending only (plane element)": c3.with_discretization(element="plane"),
        PAPER_CASE: c3,
        HORIZONTAL_CASE: c3.replace(gravity=(0.0, 0.0, -9.81)),
    }
    runs = {}
    for label, cfg in cases.items():
        runs[label] = run_scenario(cfg, plan["path"], elements=plan["t3_el"], modes="reduced",
                                   start="equilibrium" if "-Z" in label else "config")
    r.runs.update(runs)
    fig = plots.figure(2)[0]
    ax0, ax1 = fig.axes
    paths = {}
    ob = {}
    for label, sc in runs.items():
        tb = sc.table
        ax0.plot(tb["t"], tb["ob_flex"], label=label)
        ax1.plot(tb["t"], 1e3 * tb["ob_error"], label=label)
        paths[label] = tb.stack("tipB_x", "tipB_y", "tipB_z")
        ob[label] = {"ob_min_m": float(tb["ob_flex"].min()),
                     "ob_error_peak_m": float(np.abs(tb["ob_error"]).max()),
                     "tip_z_peak_m": float(np.abs(tb["tipB_z"]).max()),
                     "tip_z_range_m": float(np.ptp(tb["tipB_z"])),
                     "twist1_peak_rad": float(np.abs(tb["twist1"]).max()),
                     "twist1_range_rad": float(np.ptp(tb["twist1"])),
                     "energy_balance": energy_balance(tb)}
    first = next(iter(runs.values())).table
    ax0.plot(first["t"], first["ob_rigid"], "k:", label="rigid arm")
    ax0.set(xlabel="t [s]", ylabel="|OB| [m]", title="|OB|, Table 3 arm (Fig. 14)")
    ax1.set(xlabel="t [s]", ylabel="flexible - rigid [mm]", title="|OB| error")
    ax0.legend(fontsize="small")
    for ax in fig.axes:
        ax.grid(alpha=0.3)
    r.save(fig, "fig14_ob.png")
    r.save(plots.plot_tip_path(paths, title="Table 3 arm (Fig. 15)"), "fig15_tip_path.png")
    r.report["fig14_15"] = ob


def _forcing_hz(cfg) -> float | None:
    """The square-wave torques' fundamental [Hz]: peaks on its odd harmonics are forced
    response. None unless exactly one square-wave period."""
    periods = {tq.period for tq in cfg.torques if tq.kind == "square"}
    return 1.0 / periods.pop() if len(periods) == 1 else None


def consistent_item(r: _Run) -> None:
    """Fig. 14-18 on paper_table3_consistent.yaml beside the paper's Table 3 arm (reduced
    model), under the paper's loading and as a horizontal arm; reuses Fig. 14-15's runs."""
    from flexarm_env.analysis.paper_figures import (
        KIND_COLOURS,
        consistent_figure,
        consistent_path,
    )
    from flexarm_env.analysis.run import run_scenario
    from flexarm_env.analysis.spectra import linear_modes, spectrum_entry
    from flexarm_env.config import load_config

    plan = r.plan
    c3 = r.cfgs["table3"]
    cc = load_config(r.configs / "paper_table3_consistent.yaml")
    arms = {"paper": c3, "consistent": cc}
    loads = {"paper's loading": ("config", None),
             "horizontal arm": ("equilibrium", (0.0, 0.0, -9.81))}
    cons_runs: dict[tuple[str, str], Any] = {}
    for load, (start_at, grav) in loads.items():
        for arm, cfg in arms.items():
            if arm == "paper":  # run by fig14_15_item
                cons_runs[arm, load] = r.runs[PAPER_CASE if grav is None else HORIZONTAL_CASE]
                continue
            cfg = cfg if grav is None else cfg.replace(gravity=grav)
            cons_runs[arm, load] = run_scenario(cfg, plan["path"], elements=plan["t3_el"],
                                                modes="reduced", start=start_at)
    forcing_hz = _forcing_hz(c3)
    spectra_z = {}
    for arm in arms:
        sc = cons_runs[arm, "horizontal arm"]
        tb = sc.table
        f_hz, kinds = linear_modes(sc.model, sc.trajectory.states[0])
        dt = float(tb["t"][1] - tb["t"][0])
        spectra_z[arm] = {
            "modes": [{"hz": float(f), "kind": k} for f, k in zip(f_hz, kinds, strict=True)
                      if f <= 0.5 / dt],
            "Z": spectrum_entry(tb["tipB_z"] - tb["tipB_rigid_z"], dt, f_hz, kinds,
                                tuple(KIND_COLOURS), forcing_hz=forcing_hz)}
    r.report["consistent"] = {
        "modes_pinned": {arm: _modes_by_kind(cfg, plan["t3_el"]) for arm, cfg in arms.items()},
        "runs": {f"{arm}, {load}": _torsion_metrics(sc) for (arm, load), sc in
                 cons_runs.items()},
        "spectra_z_horizontal": spectra_z,
    }
    r.save(consistent_figure(cons_runs, spectra_z), "fig14_18_consistent.png")
    r.save(consistent_path(cons_runs), "fig15_consistent_path.png")


def _fft_case(r: _Run, key: str, label: str, cfg, start_at: str, forcing_hz) -> dict[str, Any]:
    """One full-FE run of Fig. 16-18: its spectra in the paper's window and the whole run,
    matched to the modes and to the paper's peaks, the mode drift, and its figure."""
    import numpy as np

    from flexarm_env.analysis import paper
    from flexarm_env.analysis.paper_figures import KIND_COLOURS, spectrum_figure
    from flexarm_env.analysis.run import energy_balance, run_scenario
    from flexarm_env.analysis.spectra import (
        linear_modes,
        mode_drift,
        paper_peak_matches,
        spectrum_entry,
    )

    step = int(round(1e-3 / FFT_DT))
    duration = r.plan["fft"]
    sc = run_scenario(cfg, duration, modes="full", method="DOP853", dt_out=FFT_DT,
                      start=start_at)
    tb = sc.table
    states = sc.trajectory.states
    modes_hz, kinds = linear_modes(sc.model, states[0])
    planar = bool(np.abs(tb["tipB_z"]).max() < 1e-12 and np.abs(tb["twist1"]).max() < 1e-12)
    allowed = tuple(k for k in (("inplane", "axial") if planar else KIND_COLOURS)
                    if k in kinds)
    vib = tb.stack("tipB_x", "tipB_y", "tipB_z") - tb.stack(
        "tipB_rigid_x", "tipB_rigid_y", "tipB_rigid_z")
    windows = {"paper_100": ("the paper's window, 100 samples at 1 kHz", 100 * step, step),
               "long": (f"{duration:g} s at {1e-3 / FFT_DT:g} kHz", len(tb), 1)}
    entry: dict[str, Any] = {
        "label": label, "duration_s": duration, "dt_out_s": FFT_DT,
        "elements_per_link": sc.model.elements_per_link, "nq": sc.model.nq,
        "method": "DOP853", "planar": planar, "excited_kinds": list(allowed),
        "wall_time_s": sc.trajectory.wall_time, "nfev": sc.trajectory.nfev,
        "energy_balance": energy_balance(tb), "forcing_hz": forcing_hz,
        "theta_range_rad": [[float(tb[n].min()), float(tb[n].max())]
                            for n in ("theta1", "theta2")],
        "modes": [{"hz": float(f), "kind": k}
                  for f, k in zip(modes_hz, kinds, strict=True) if f <= FFT_FMAX],
        "windows": {w: lab for w, (lab, _, _) in windows.items()}, "spectra": {},
        "paper_peaks": {},
    }
    for wname, (_, n, stp) in windows.items():
        seg = vib[:n:stp]
        entry["spectra"][wname] = {
            axis: spectrum_entry(seg[:, i], FFT_DT * stp, modes_hz, kinds, allowed,
                                 fmax=FFT_FMAX, forcing_hz=forcing_hz)
            for i, axis in enumerate("XYZ")}
        entry["paper_peaks"][wname] = {
            axis: paper_peak_matches(entry["spectra"][wname][axis], paper.FFT_PEAKS_HZ[axis])
            for axis in "XYZ"}
    entry["drift"] = mode_drift(sc.model, states, modes_hz, kinds, allowed)
    fig = spectrum_figure(
        vib, FFT_DT, list(windows.values()), modes_hz, kinds,
        allowed, f"Fig. 16-18, full FE model (Table 3, {sc.model.nq} coordinates): "
                 f"{label}", FFT_FMAX)
    r.save(fig, f"fig16_18_fft_full_{key}.png")
    return entry


def fig16_18_item(r: _Run) -> None:
    """Fig. 16-18: spectra of tip B's vibration on the full FE model (DOP853), the paper's
    loading and the horizontal arm, with the peak table."""
    from flexarm_env.analysis.paper_figures import peaks_markdown

    c3 = r.cfgs["table3"]
    cases = {
        "paper": (PAPER_CASE, c3, "config"),
        "horizontal": (HORIZONTAL_CASE, c3.replace(gravity=(0.0, 0.0, -9.81)), "equilibrium"),
    }
    forcing_hz = _forcing_hz(c3)
    spectra = {key: _fft_case(r, key, label, cfg, start_at, forcing_hz)
               for key, (label, cfg, start_at) in cases.items()}
    r.report["fig16_18"] = spectra
    r.write("fig16_18_peaks.md", peaks_markdown(spectra, FFT_FMAX))


#: The paper's items in the order they run (later items reuse earlier runs): progress label
#: and function.
ITEMS = (
    ("Table 4", table4_item),
    ("Table 5 / Fig. 19-21", table5_item),
    ("Fig. 3-5 (Table 2, full coupling, gravity)", fig3_5_item),
    ("Fig. 7-13 (tip velocities, coupled vs decoupled, no gravity)", fig7_13_item),
    ("Fig. 14-15 (OB, 3-D path, reduced model)", fig14_15_item),
    ("Fig. 14-18 on paper_table3_consistent.yaml (reduced model)", consistent_item),
    ("Fig. 16-18 (spectra, full FE model, DOP853)", fig16_18_item),
)


def run(args: argparse.Namespace) -> int:
    """Run every item of :data:`ITEMS` and write ``report.json``; returns the exit status."""
    from flexarm_env.analysis.run import check_out_dir
    from flexarm_env.cli import UsageError

    try:
        out = check_out_dir(args.out, args.force)
    except FileExistsError as exc:
        raise UsageError(str(exc)) from None
    configs = Path(args.configs)
    if not configs.is_dir():
        raise UsageError(f"--configs {configs} is not a directory")
    r = _Run(out, configs, args.quick, args.quiet)
    out.mkdir(parents=True, exist_ok=True)
    for label, item in ITEMS:
        r.say(label)
        item(r)
    r.report["files"] = r.files
    r.report["wall_time_s"] = time.perf_counter() - r.start
    with open(out / "report.json", "w", encoding="utf-8") as stream:
        json.dump(r.report, stream, indent=1, default=float)
        stream.write("\n")
    r.say(f"wrote {len(r.files) + 1} files to {out}")
    return 0
