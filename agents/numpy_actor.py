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
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["NumpyActor", "NumpyActorAgent"]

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


class NumpyActorAgent:
    """An :class:`agents.evaluate.SB3Agent`'s inputs (normalisation, frame stack) into a
    :class:`NumpyActor`, clipped to the action bounds: a ``predict`` policy."""

    def __init__(self, agent: Any):
        self.agent = agent
        self.actor = NumpyActor.from_sb3(agent.model)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        action = self.actor(self.agent.inputs(observation, episode_start))
        return np.clip(action, -1.0, 1.0), state
