"""The trained yaw policy as plain arrays: NumPy inference and a JSON card (no torch).

File format
-----------
A policy is two files side by side with the same stem:

``NAME.npz`` (``np.savez``, read with ``allow_pickle=False``)
    The actor's deterministic path: ``w0, b0, ..., w{L-1}, b{L-1}`` for the hidden layers
    (``latent_pi``, ReLU after each) and ``mu_w, mu_b`` for the mean head. ``w_i`` has the PyTorch
    layout ``(out, in)``, float32.
``NAME.json`` (the card)
    ``format`` (``rldwa-yaw-policy``), ``version``, ``obs`` (kind, size, names, low, high),
    ``action`` (scale in rad/s), ``net_arch``, ``activation``, ``weights_sha256`` and the
    ``training`` and ``evaluation`` records.

Inference is SB3's deterministic action mapped to the yaw rate::

    h_0 = obs,  h_{i+1} = relu(W_i h_i + b_i),  omega = scale * tanh(W_mu h_L + b_mu)   [rad/s]

(SB3's ``predict(deterministic=True)`` returns ``tanh(W_mu h_L + b_mu)`` for a ``Box(-1, 1)``
action space; the environment multiplies by ``scale``.) Export from a trained SB3 model is
:func:`rldwa.rl.policy.from_sb3` (training side).
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rldwa.atomic import atomic_open, atomic_write_text
from rldwa.errors import PolicyError

FORMAT = "rldwa-yaw-policy"
VERSION = 1
CARD_FIELDS = ("format", "version", "obs", "action", "net_arch", "activation", "weights_sha256")


def default_policy_path() -> Path:
    """Path of the shipped policy's weights (``rldwa/policies/omni_yaw_sac.npz``)."""
    return Path(__file__).resolve().parents[1] / "policies" / "omni_yaw_sac.npz"


def _paths(path: str | Path) -> tuple[Path, Path]:
    p = Path(path)
    if p.suffix == ".json":
        return p.with_suffix(".npz"), p
    if p.suffix != ".npz":
        p = p.with_name(p.name + ".npz")
    return p, p.with_suffix(".json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class NumpyPolicy:
    """Deterministic SAC actor evaluated with NumPy only.

    Parameters
    ----------
    layers : sequence of (ndarray, ndarray)
        Hidden layers ``(W (out, in), b (out,))``, ReLU after each.
    mu : (ndarray, ndarray)
        Mean head ``(W (1, in), b (1,))``.
    action_scale : float
        Yaw rate of the action +1, rad/s.
    card : mapping, optional
        The JSON card (observation spec, training record, ...).
    """

    def __init__(
        self,
        layers: list[tuple[np.ndarray, np.ndarray]],
        mu: tuple[np.ndarray, np.ndarray],
        action_scale: float = 1.5,
        card: Mapping[str, Any] | None = None,
    ) -> None:
        # Stored transposed (in, out) so that a row batch is ``x @ W + b``.
        self._w = [np.ascontiguousarray(w.T, dtype=np.float32) for w, _ in layers]
        self._b = [np.asarray(b, dtype=np.float32) for _, b in layers]
        self._mu_w = np.ascontiguousarray(np.asarray(mu[0], np.float32).T)
        self._mu_b = np.asarray(mu[1], dtype=np.float32)
        self.action_scale = float(action_scale)
        self.card: dict[str, Any] = dict(card or {})
        self.obs_size = int(self._w[0].shape[0]) if self._w else int(self._mu_w.shape[0])

    # ------------------------------------------------------------------ inference
    def action(self, obs: np.ndarray) -> np.ndarray:
        """Normalised action ``tanh(mu(obs))`` in [-1, 1] (SB3's deterministic predict).

        Parameters
        ----------
        obs : ndarray, shape (n,) or (B, n)

        Returns
        -------
        ndarray of float32, shape (1,) or (B, 1)
        """
        x = np.asarray(obs, dtype=np.float32)
        if x.shape[-1] != self.obs_size or x.ndim not in (1, 2):
            raise PolicyError(
                f"observation has shape {x.shape}, the policy expects (..., {self.obs_size})"
            )
        for w, b in zip(self._w, self._b, strict=True):
            x = x @ w
            x += b
            np.maximum(x, 0.0, out=x)
        return np.tanh(x @ self._mu_w + self._mu_b)

    def act(self, obs: np.ndarray) -> float | np.ndarray:
        """Yaw-rate command, rad/s: a float for one observation (n,), an array (B,) for a batch."""
        a = self.action(obs)[..., 0] * self.action_scale
        return float(a) if a.ndim == 0 else a

    __call__ = act

    # ------------------------------------------------------------------ arrays
    def arrays(self) -> dict[str, np.ndarray]:
        """The weights in the file layout (``w0, b0, ..., mu_w, mu_b``; W as (out, in))."""
        out: dict[str, np.ndarray] = {}
        for i, (w, b) in enumerate(zip(self._w, self._b, strict=True)):
            out[f"w{i}"] = w.T.copy()
            out[f"b{i}"] = b.copy()
        out["mu_w"] = self._mu_w.T.copy()
        out["mu_b"] = self._mu_b.copy()
        return out

    @property
    def net_arch(self) -> list[int]:
        """Hidden layer widths."""
        return [int(w.shape[1]) for w in self._w]

    # ------------------------------------------------------------------ I/O
    def save(self, path: str | Path, card: Mapping[str, Any] | None = None) -> Path:
        """Write ``NAME.npz`` and its card ``NAME.json``; returns the ``.npz`` path.

        ``card`` entries (e.g. ``obs``, ``training``, ``evaluation``) are merged over the card held
        by the policy; ``format``, ``version``, ``net_arch``, ``activation``, ``action`` and
        ``weights_sha256`` are always rewritten from the weights.
        """
        npz, js = _paths(path)
        merged = {**self.card, **dict(card or {})}
        if "obs" not in merged:
            raise PolicyError("the policy card needs an 'obs' entry (kind, size, names, low, high)")
        if int(merged["obs"].get("size", -1)) != self.obs_size:
            raise PolicyError(
                f"card obs size {merged['obs'].get('size')} != policy input size {self.obs_size}"
            )
        with atomic_open(npz, "wb", what="policy weights") as fh:
            np.savez(fh, **self.arrays())
        merged.update(
            format=FORMAT,
            version=VERSION,
            net_arch=self.net_arch,
            activation="relu",
            action={"scale": self.action_scale, "unit": "rad/s", "squash": "tanh"},
            weights_sha256=_sha256(npz),
        )
        atomic_write_text(js, json.dumps(_jsonable(merged), indent=2, sort_keys=True) + "\n")
        self.card = merged
        return npz

    @classmethod
    def load(cls, path: str | Path, obs_size: int | None = None) -> NumpyPolicy:
        """Read a policy written by :meth:`save` (either file of the pair may be given).

        Parameters
        ----------
        path : str or Path
            ``NAME.npz`` or ``NAME.json``.
        obs_size : int, optional
            If given, the expected observation size (a mismatch is an error).

        Raises
        ------
        PolicyError
            A file is missing, truncated or corrupt, an array is missing or has the wrong shape,
            the card lacks a field or does not match the weights.
        """
        npz, js = _paths(path)
        for p in (npz, js):
            if not p.is_file():
                raise PolicyError(f"policy file not found: {p}")
        try:
            card = json.loads(js.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise PolicyError(f"cannot read policy card {js}: {exc}") from None
        if not isinstance(card, dict):
            raise PolicyError(f"policy card {js} is not a JSON object")
        missing = [f for f in CARD_FIELDS if f not in card]
        if missing:
            raise PolicyError(f"policy card {js} lacks field {missing[0]!r}")
        if card["format"] != FORMAT:
            raise PolicyError(f"policy card {js}: format {card['format']!r} is not {FORMAT!r}")
        if card["version"] != VERSION:
            raise PolicyError(f"policy card {js}: unsupported version {card['version']!r}")
        if _sha256(npz) != card["weights_sha256"]:
            raise PolicyError(f"policy weights {npz} do not match their card (sha256 differs)")
        try:
            with np.load(npz, allow_pickle=False) as data:
                arrays = {k: np.asarray(data[k]) for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise PolicyError(f"cannot read policy weights {npz}: {exc}") from None
        try:
            arch = [int(n) for n in card["net_arch"]]
            obs = card["obs"]
            size = int(obs["size"])
            scale = float(card["action"]["scale"])
        except (TypeError, KeyError, ValueError) as exc:
            raise PolicyError(f"policy card {js} is malformed: {exc!r}") from None
        layers = []
        fan_in = size
        for i, width in enumerate(arch):
            w, b = _get(arrays, f"w{i}", (width, fan_in), npz), _get(arrays, f"b{i}", (width,), npz)
            layers.append((w, b))
            fan_in = width
        mu = (_get(arrays, "mu_w", (1, fan_in), npz), _get(arrays, "mu_b", (1,), npz))
        known = {f"{p}{i}" for i in range(len(arch)) for p in "wb"} | {"mu_w", "mu_b"}
        extra = set(arrays) - known
        if extra:
            raise PolicyError(f"policy weights {npz} hold unexpected array {sorted(extra)[0]!r}")
        for key in ("low", "high", "names"):
            if len(obs.get(key, ())) != size:
                raise PolicyError(f"policy card {js}: obs.{key} does not have {size} entries")
        if obs_size is not None and obs_size != size:
            raise PolicyError(f"policy {npz} takes {size} inputs, expected {obs_size}")
        return cls(layers, mu, scale, card)


def _get(
    arrays: dict[str, np.ndarray], key: str, shape: tuple[int, ...], where: Path
) -> np.ndarray:
    if key not in arrays:
        raise PolicyError(f"policy weights {where} lack array {key!r}")
    a = arrays[key]
    if a.shape != shape:
        raise PolicyError(
            f"policy weights {where}: array {key!r} has shape {a.shape}, expected {shape}"
        )
    if not np.issubdtype(a.dtype, np.floating) or not np.all(np.isfinite(a)):
        raise PolicyError(f"policy weights {where}: array {key!r} is not finite floating point")
    return a


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    return x
