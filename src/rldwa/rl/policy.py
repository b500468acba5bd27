"""Export of a trained SB3 SAC actor to the run-time :class:`~rldwa.control.policy.NumpyPolicy`.

The policy itself (file format, NumPy inference, card) lives in :mod:`rldwa.control.policy`,
which runs on the robot without torch; it is re-exported here for the training code.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.errors import PolicyError

__all__ = ["NumpyPolicy", "default_policy_path", "from_sb3"]


def from_sb3(
    model: Any, card: Mapping[str, Any] | None = None, action_scale: float = 1.5
) -> NumpyPolicy:
    """Extract the deterministic actor path of an SB3 SAC model (``latent_pi`` + ``mu``).

    The actor's ``log_std`` head is not exported (the deterministic action does not use it).
    Imports torch lazily (only here, at export time).
    """
    import torch.nn as nn

    actor = model.actor
    linears = [m for m in actor.latent_pi if isinstance(m, nn.Linear)]
    other = [m for m in actor.latent_pi if not isinstance(m, (nn.Linear, nn.ReLU))]
    if other:
        raise PolicyError(f"cannot export actor: unsupported layer {type(other[0]).__name__}")
    if type(actor.features_extractor).__name__ != "FlattenExtractor":
        raise PolicyError("cannot export actor: only the FlattenExtractor is supported")
    if actor.mu.out_features != 1:
        raise PolicyError(f"cannot export actor: expected 1 action, got {actor.mu.out_features}")
    layers = [(_np(m.weight), _np(m.bias)) for m in linears]
    return NumpyPolicy(layers, (_np(actor.mu.weight), _np(actor.mu.bias)), action_scale, card)


def _np(t: Any) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float32)
