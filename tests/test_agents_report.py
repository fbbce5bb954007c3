"""Paired comparison of policies on the same episodes (agents.report.paired_differences):
the mean difference, its bootstrap interval and the exact sign test, against values worked
out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from agents.report import paired_differences, paired_table


def _results(**policies):
    return {"policies": {name: {"episodes": [
        {"success": float(s), "return": float(r), "rms_tip_deflection": float(d)}
        for s, r, d in zip(*columns, strict=True)]} for name, columns in policies.items()}}


def test_paired_return_difference_cancels_the_episode_spread():
    """Returns spread over +-60 between episodes, a policy 1.0 better on each up to noise of
    0.5: the paired interval holds the true 1.0 and is a few tenths wide, where unpaired
    intervals of two means over these episodes would be ~10 wide."""
    rng = np.random.default_rng(3)
    n = 400
    base = rng.normal(-90.0, 60.0, n)
    better = base + 1.0 + rng.normal(0.0, 0.5, n)
    zeros, ones = np.zeros(n), np.ones(n)
    paired = paired_differences(_results(lqr=(zeros, base, ones), x=(zeros, better, ones)))
    d = paired["x"]["return"]
    diff = better - base
    assert d["mean"] == pytest.approx(diff.mean(), rel=1e-12)
    # standard error 0.5 / sqrt(400) = 0.025: the 95 % interval is about +-0.05
    assert d["low"] < 1.0 < d["high"] and 0.05 < d["high"] - d["low"] < 0.15
    assert d["wins"] == int(np.sum(diff > 0)) and d["losses"] == n - d["wins"]
    assert d["p"] < 1e-10
    # identical success and deflection on every episode: a point interval, no test
    for key in ("success", "rms_tip_deflection"):
        assert paired["x"][key] == {"mean": 0.0, "low": 0.0, "high": 0.0, "wins": 0,
                                    "losses": 0, "p": 1.0}


def test_few_differing_successes_are_judged_by_the_sign_test():
    """Three episodes won and none lost: exact McNemar p = 2 / 2^3 = 0.25; an RMS deflection
    that is lower counts as a win."""
    n = 50
    s0 = np.zeros(n)
    s1 = s0.copy()
    s1[:3] = 1.0
    r = np.zeros(n)
    d0 = np.full(n, 2e-3)
    d1 = d0.copy()
    d1[:5] = 1e-3  # lower deflection on five episodes
    paired = paired_differences(_results(lqr=(s0, r, d0), x=(s1, r, d1)))
    success = paired["x"]["success"]
    assert success["mean"] == pytest.approx(0.06)
    assert (success["wins"], success["losses"]) == (3, 0)
    assert success["p"] == pytest.approx(0.25)
    deflection = paired["x"]["rms_tip_deflection"]
    assert (deflection["wins"], deflection["losses"]) == (5, 0)
    assert deflection["mean"] == pytest.approx(-1e-4) and deflection["p"] == pytest.approx(
        2 / 2**5)
    table = paired_table(_results(lqr=(s0, r, d0), x=(s1, r, d1)), paired)
    assert table.splitlines()[2].startswith("| `x` | +0.060 [") and "(3/0, p 0.25)" in table


def test_one_policy_has_nothing_to_pair():
    assert paired_differences(_results(lqr=(np.zeros(3), np.zeros(3), np.zeros(3)))) == {}
