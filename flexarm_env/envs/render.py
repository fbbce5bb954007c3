"""Drawing of the flexible arm for ``render()``: a top view beside a side view.

Imported lazily by the environments (it imports matplotlib). The top view (X-Y) shows both links
with their in-plane deflection exaggerated, the rigid arm at the same joint angles (dashed) and
the target. The side view unrolls the arm along its length (horizontal axis: distance along the
links from joint 1) and plots each point's height Z, exaggerated, so link 1's twist tilting link
2 and the out-of-plane bending are visible whatever the joint angles; the twist of each link's tip
section is drawn as a small tilted bar (same exaggeration) and the target's height is marked.
The exaggeration factors are printed in the titles.
"""

from __future__ import annotations

import numpy as np

from flexarm_env.dynamics.kinematics import link_points, tip_deflections
from flexarm_env.dynamics.model import FlexArmModel

__all__ = ["ArmRenderer", "INPLANE_EXAGGERATION", "OUTPLANE_EXAGGERATION"]

#: Factor on the in-plane deflection in the top view.
INPLANE_EXAGGERATION = 5.0
#: Factor on heights (Z) and twists in the side view.
OUTPLANE_EXAGGERATION = 20.0

_POINTS = 16


class ArmRenderer:
    """Draws one arm state into an RGB array (and a window in ``human`` mode).

    Parameters
    ----------
    model : FlexArmModel
    human : bool
        Also show the frame in a matplotlib window (needs an interactive backend), paced at
        `fps`.
    fps : int
        Frames a second of the window.
    width, height : int
        Pixels of the frame.
    """

    def __init__(self, model: FlexArmModel, human: bool = False, fps: int = 100,
                 width: int = 800, height: int = 400):
        if human:
            import matplotlib.pyplot as plt

            self._plt = plt
            figure = plt.figure(figsize=(width / 100, height / 100), dpi=100)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._plt = None
            figure = Figure(figsize=(width / 100, height / 100), dpi=100)
            FigureCanvasAgg(figure)
        self.model = model
        self.human = human
        self.fps = fps
        self.figure = figure
        self.lengths = np.array([link.length for link in model.config.links])
        self._x = [np.linspace(0.0, length, _POINTS) for length in self.lengths]
        self._build()

    def _build(self) -> None:
        fig = self.figure
        reach = float(self.lengths.sum())
        top, side = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.3]})
        fig.subplots_adjust(left=0.07, right=0.98, bottom=0.12, top=0.88, wspace=0.25)
        lim = 1.1 * reach
        top.set_xlim(-lim, lim)
        top.set_ylim(-lim, lim)
        top.set_aspect("equal")
        top.set_xlabel("X [m]")
        top.set_ylabel("Y [m]")
        top.set_title(f"top view (in-plane deflection x{INPLANE_EXAGGERATION:g})", fontsize=9)
        top.grid(alpha=0.3)
        (self._rigid,) = top.plot([], [], "--", color="0.6", lw=1.0, label="rigid arm")
        (self._link1,) = top.plot([], [], "-", color="tab:blue", lw=3.0, label="link 1")
        (self._link2,) = top.plot([], [], "-", color="tab:orange", lw=3.0, label="link 2")
        (self._joints,) = top.plot([], [], "o", color="k", ms=5)
        (self._target_top,) = top.plot([], [], "x", color="tab:red", ms=10, mew=2,
                                       label="target")
        top.legend(loc="lower left", fontsize=7, framealpha=0.6)

        side.set_xlim(-0.02 * reach, 1.05 * reach)
        side.set_ylim(-0.25 * reach, 0.25 * reach)
        side.set_xlabel("distance along the arm [m]")
        side.set_ylabel(f"Z x{OUTPLANE_EXAGGERATION:g} [m]")
        side.set_title(f"side view, unrolled (height and twist x{OUTPLANE_EXAGGERATION:g})",
                       fontsize=9)
        side.grid(alpha=0.3)
        side.axhline(0.0, color="0.6", ls="--", lw=1.0)
        side.axvline(self.lengths[0], color="0.8", lw=0.8)
        (self._side1,) = side.plot([], [], "-", color="tab:blue", lw=3.0)
        (self._side2,) = side.plot([], [], "-", color="tab:orange", lw=3.0)
        (self._twist1,) = side.plot([], [], "-", color="tab:green", lw=2.5, label="tip twist")
        (self._twist2,) = side.plot([], [], "-", color="tab:green", lw=2.5)
        (self._target_side,) = side.plot([], [], "x", color="tab:red", ms=10, mew=2)
        side.legend(loc="lower left", fontsize=7, framealpha=0.6)
        self._text = side.text(0.02, 0.97, "", transform=side.transAxes, va="top",
                               fontsize=8, family="monospace")
        self._top, self._side = top, side

    def draw(self, state: np.ndarray, target_tip: np.ndarray, time: float) -> np.ndarray:
        """Draw `state` ``(nx,)`` with the target point ``(3,)``; return the RGB frame
        ``(height, width, 3)`` uint8."""
        model = self.model
        q = np.asarray(state[: model.nq], dtype=float)[None]
        pts = [link_points(model, q, link, self._x[link])[0] for link in (0, 1)]
        theta1, theta2 = q[0, 0], q[0, 1]
        L1 = self.lengths[0]
        a1, a12 = theta1, theta1 + theta2
        elbow = np.array([L1 * np.cos(a1), L1 * np.sin(a1)])
        rigid = [np.outer(self._x[0], [np.cos(a1), np.sin(a1)]),
                 elbow + np.outer(self._x[1], [np.cos(a12), np.sin(a12)])]
        top = [r + INPLANE_EXAGGERATION * (p[:, :2] - r) for p, r in zip(pts, rigid, strict=True)]
        self._rigid.set_data(np.r_[rigid[0][:, 0], rigid[1][:, 0]],
                             np.r_[rigid[0][:, 1], rigid[1][:, 1]])
        self._link1.set_data(top[0][:, 0], top[0][:, 1])
        self._link2.set_data(top[1][:, 0], top[1][:, 1])
        self._joints.set_data([0.0, top[0][-1, 0]], [0.0, top[0][-1, 1]])
        self._target_top.set_data([target_tip[0]], [target_tip[1]])

        k = OUTPLANE_EXAGGERATION
        s1, s2 = self._x[0], L1 + self._x[1]
        self._side1.set_data(s1, k * pts[0][:, 2])
        self._side2.set_data(s2, k * pts[1][:, 2])
        twist = tip_deflections(model, q).twist
        bar = 0.04 * self.lengths.sum()
        for line, s, z, phi in ((self._twist1, s1[-1], pts[0][-1, 2], twist[0][0]),
                                (self._twist2, s2[-1], pts[1][-1, 2], twist[1][0])):
            angle = 0.5 * np.pi + k * phi
            dx, dz = bar * np.cos(angle), bar * np.sin(angle)
            line.set_data([s - dx, s + dx], [k * z - dz, k * z + dz])
        self._target_side.set_data([s2[-1]], [k * target_tip[2]])
        tip = pts[1][-1]
        self._text.set_text(
            f"t = {time:6.2f} s\n"
            f"tip z = {1000 * tip[2]:+7.2f} mm\n"
            f"twist = {twist[0][0]:+.4f}, {twist[1][0]:+.4f} rad\n"
            f"error = {1000 * np.linalg.norm(target_tip - tip):7.1f} mm")
        canvas = self.figure.canvas
        canvas.draw()
        frame = np.asarray(canvas.buffer_rgba())[..., :3].copy()
        if self.human:
            self._plt.pause(1.0 / self.fps)
        return frame

    def close(self) -> None:
        if self._plt is not None:
            self._plt.close(self.figure)
