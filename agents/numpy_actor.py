"""The deterministic action of an SB3 MLP actor, evaluated in numpy: one arm in microseconds.

SB3's ``predict`` on a single observation spends a few hundred microseconds around a network
that needs a few (tensor conversion, the action distribution, the action-space clip), more
than the controller it stands in for on a real arm has to spare. SB3 documents exporting the
actor (ONNX, TorchScript) for deployment; ONNX Runtime would be one more dependency, and the
actor of an ``MlpPolicy`` is a chain of linear layers and one activation, so this module reads
the weights out of the torch modules and evaluates the same chain in numpy (float32, as torch
does). It covers what :mod:`agents.distill` writes and ``MlpPolicy`` actors of PPO (mean
action) and SAC/TD3 (``tanh`` squashed for SAC); any other layer is refused by name.

:class:`NumpyActorAgent` wraps it with an :class:`agents.evaluate.SB3Agent`'s observation
normalisation and frame stack, as a ``predict`` policy (``benchmarks/mpc_latency.py`` times it).
For one observation at a time (a real arm) with ReLU or tanh layers it runs normalisation,
frame stack and network in one compiled (numba) call, :func:`_single_step`: numpy's per-call
overhead over a dozen small operations cost more than the arithmetic (about 75 us against
MPC's 0.9 ms, measured on the loaded 2-core machine).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

__all__ = ["NumpyActor", "NumpyActorAgent"]

#: Activations :func:`_single_step` evaluates, by code.
_COMPILED_ACTIVATIONS = {"ReLU": 0, "Tanh": 1}

_ACTIVATIONS = {
    "ReLU": lambda x: np.maximum(x, 0.0),
    "Tanh": np.tanh,
    "ELU": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
    "LeakyReLU": lambda x: np.where(x > 0, x, 0.01 * x),
}


def _layers(modules: Any) -> list[tuple[str, Any]]:
    """``("linear", (W, b))`` and ``("activation", name)`` of a torch module chain."""
    import torch

    out: list[tuple[str, Any]] = []
    for module in modules:
        if isinstance(module, torch.nn.Sequential):
            out += _layers(module)
        elif isinstance(module, torch.nn.Linear):
            out.append(("linear", (module.weight.detach().numpy().T.copy(),
                                   module.bias.detach().numpy().copy())))
        elif type(module).__name__ in _ACTIVATIONS:
            out.append(("activation", type(module).__name__))
        elif not isinstance(module, (torch.nn.Identity, torch.nn.Flatten)):
            raise ValueError(f"NumpyActor: unsupported layer {type(module).__name__}")
    return out


class NumpyActor:
    """The deterministic action of an SB3 ``MlpPolicy`` actor, in numpy.

    Parameters
    ----------
    layers : list
        ``("linear", (W, b))`` (``y = x @ W + b``, float32) and ``("activation", name)`` in
        order.
    squash : bool
        Apply ``tanh`` to the output (SAC's squashed Gaussian mean).
    """

    def __init__(self, layers: list[tuple[str, Any]], squash: bool = False):
        self.layers = layers
        self.squash = squash

    @classmethod
    def from_sb3(cls, model: Any) -> NumpyActor:
        """Read the actor of an SB3 PPO/A2C (``ActorCriticPolicy``), SAC or TD3 model."""
        policy = model.policy
        if hasattr(policy, "mlp_extractor"):  # on-policy actor-critic
            if type(policy.features_extractor).__name__ not in ("FlattenExtractor",):
                raise ValueError("NumpyActor: unsupported features extractor "
                                 f"{type(policy.features_extractor).__name__}")
            body = list(policy.mlp_extractor.policy_net)
            return cls(_layers([*body, policy.action_net]))
        actor = getattr(policy, "actor", None)
        if actor is not None and hasattr(actor, "mu"):
            if hasattr(actor, "latent_pi"):  # SAC: mean of the squashed Gaussian
                return cls(_layers([*actor.latent_pi, actor.mu]), squash=True)
            return cls(_layers(list(actor.mu)))  # TD3: mu ends in its own tanh
        raise ValueError(f"NumpyActor: unsupported policy {type(policy).__name__}")

    def __call__(self, x: np.ndarray) -> np.ndarray:
        y = np.asarray(x, dtype=np.float32)
        for kind, value in self.layers:
            y = y @ value[0] + value[1] if kind == "linear" else _ACTIVATIONS[value](y)
        return np.tanh(y) if self.squash else y


@njit(cache=True)
def _single_step(obs, start, stack, mean, std, clip, weights, biases, activation, squash):
    """One observation through the normalisation, the frame stack (updated in place) and the
    network (``weights[l]`` of shape (in, out), float32; activation 0 ReLU, 1 tanh)."""
    d = obs.shape[0]
    n = stack.shape[0]
    if start:
        stack[:] = 0.0
    else:
        for i in range(n - d):
            stack[i] = stack[i + d]
    for i in range(d):
        z = (np.float64(obs[i]) - mean[i]) / std[i]
        stack[n - d + i] = min(max(z, -clip), clip)
    x = stack.copy()
    layers = len(weights)
    for layer in range(layers):
        W = weights[layer]
        y = biases[layer].copy()
        for i in range(W.shape[0]):
            xi = x[i]
            if xi != 0.0:
                for j in range(W.shape[1]):
                    y[j] += xi * W[i, j]
        if layer < layers - 1:
            for j in range(y.shape[0]):
                y[j] = max(y[j], np.float32(0.0)) if activation == 0 else np.tanh(y[j])
        x = y
    if squash:
        x = np.tanh(x)
    for j in range(x.shape[0]):
        x[j] = min(max(x[j], np.float32(-1.0)), np.float32(1.0))
    return x


class NumpyActorAgent:
    """An :class:`agents.evaluate.SB3Agent`'s inputs (normalisation, frame stack) into a
    :class:`NumpyActor`, clipped to the action bounds: a ``predict`` policy. One observation
    at a time with ReLU or tanh layers and frozen ``VecNormalize`` statistics (or none) takes
    the compiled path; it gives the numpy path's action to float32 rounding (tested)."""

    def __init__(self, agent: Any):
        self.agent = agent
        self.actor = NumpyActor.from_sb3(agent.model)
        kinds = [kind for kind, _ in self.actor.layers]
        names = {value for kind, value in self.actor.layers if kind == "activation"}
        hidden = len(kinds) // 2
        self._compiled = None
        # what _single_step evaluates: linear, activation, ..., linear, one activation kind
        if kinds == ["linear", "activation"] * hidden + ["linear"] and len(names) <= 1 and (
                names <= set(_COMPILED_ACTIVATIONS)) and (
                agent.normalizer is None or agent.observation_scaling is not None):
            width = self.actor.layers[0][1][0].shape[0]
            d = width // agent.frame_stack
            if agent.observation_scaling is not None:
                mean, std, clip = agent.observation_scaling
            else:
                mean, std, clip = np.zeros(d), np.ones(d), np.inf
            linear = [value for kind, value in self.actor.layers if kind == "linear"]
            self._compiled = (
                np.asarray(mean, np.float64), np.asarray(std, np.float64), float(clip),
                tuple(np.ascontiguousarray(W, np.float32) for W, _ in linear),
                tuple(np.ascontiguousarray(b, np.float32) for _, b in linear),
                _COMPILED_ACTIVATIONS[names.pop()] if names else 0, self.actor.squash)
            self._stack = np.zeros(width, np.float32)
            # compile (or load numba's cache) now, not on a real arm's first action
            _single_step(np.zeros(d, np.float32), True, self._stack.copy(), *self._compiled)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float32)
        if self._compiled is not None and obs.ndim == 1:
            start = True if episode_start is None else bool(np.asarray(episode_start).all())
            return _single_step(obs, start, self._stack, *self._compiled), state
        action = self.actor(self.agent.inputs(observation, episode_start))
        return np.clip(action, -1.0, 1.0), state
