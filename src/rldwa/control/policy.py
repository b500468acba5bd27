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
    ``training`` and ``evaluation`` records; optionally ``inference`` (``mirror``: true/false;
    ``feedforward``: ``{"gain": k}``, the residual law of
    :class:`rldwa.control.heading.SacHeading`).

Inference is SB3's deterministic action mapped to the yaw rate::

    h_0 = obs,  h_{i+1} = relu(W_i h_i + b_i),  omega = scale * tanh(W_mu h_L + b_mu)   [rad/s]

(SB3's ``predict(deterministic=True)`` returns ``tanh(W_mu h_L + b_mu)`` for a ``Box(-1, 1)``
action space; the environment multiplies by ``scale``.) Export from a trained SB3 model is
:func:`rldwa.rl.policy.from_sb3` (training side).

Inference runs in a compiled loop (:func:`_forward`, numba): float32 throughout, each output
summed over its inputs in input order in blocks of :data:`BLOCK` (a multiply, then an add, no
fused multiply-add), so a row's action does not depend on the other rows of its batch (the
mirrored pair of :class:`rldwa.control.heading.SacHeading` gives the same as two single rows),
nor on the BLAS library or the CPU's vector width. BLAS's ``sgemm``
(:meth:`NumpyPolicy.action_reference`, the NumPy form, kept and tested) orders its sums its own
way and with FMA: the two differ by a few float32 ulp (tests bound the difference; seeded runs
stay bitwise reproducible). The loop is ~2-3x faster on the shipped 6-512-256-256-1 net for
the batch of 2, where ``sgemm`` spends most of its time on set-up.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rldwa.atomic import atomic_open, atomic_write_text
from rldwa.config import RobotConfig
from rldwa.errors import PolicyError, RldwaError
from rldwa.jit import njit_cached
from rldwa.safeio import check_regular_file, load_npz, npz_header_bytes, read_text, short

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
    action_scale : float, optional
        Yaw rate of the action +1, rad/s (default: the yaw-rate limit ``RobotConfig.max_omega``,
        the scale the training environment uses).
    card : mapping, optional
        The JSON card (observation spec, training record, ...).
    """

    def __init__(
        self,
        layers: list[tuple[np.ndarray, np.ndarray]],
        mu: tuple[np.ndarray, np.ndarray],
        action_scale: float | None = None,
        card: Mapping[str, Any] | None = None,
    ) -> None:
        # Stored transposed (in, out) so that a row batch is ``x @ W + b``.
        self._w = [np.ascontiguousarray(w.T, dtype=np.float32) for w, _ in layers]
        self._b = [np.asarray(b, dtype=np.float32) for _, b in layers]
        self._mu_w = np.ascontiguousarray(np.asarray(mu[0], np.float32).T)
        self._mu_b = np.asarray(mu[1], dtype=np.float32)
        self.action_scale = float(RobotConfig().max_omega if action_scale is None
                                  else action_scale)
        self.card: dict[str, Any] = dict(card or {})
        self.obs_size = int(self._w[0].shape[0]) if self._w else int(self._mu_w.shape[0])
        # The kernel's arguments: a homogeneous tuple (a placeholder when there is no hidden layer).
        self._wt = tuple(self._w) or (self._mu_w,)
        self._bt = tuple(self._b) or (self._mu_b,)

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
        x = self._input(obs)
        rows = np.ascontiguousarray(x.reshape(-1, self.obs_size))
        out = _forward(rows, self._wt, self._bt, len(self._w), self._mu_w, self._mu_b)
        return np.tanh(out.reshape((*x.shape[:-1], 1)))

    def action_reference(self, obs: np.ndarray) -> np.ndarray:
        """:meth:`action` with NumPy's ``@`` (BLAS ``sgemm``), equal to it to a few float32 ulp."""
        x = self._input(obs)
        for w, b in zip(self._w, self._b, strict=True):
            x = x @ w
            x += b
            np.maximum(x, 0.0, out=x)
        return np.tanh(x @ self._mu_w + self._mu_b)

    def _input(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if x.shape[-1] != self.obs_size or x.ndim not in (1, 2):
            raise PolicyError(
                f"observation has shape {x.shape}, the policy expects (..., {self.obs_size})"
            )
        return x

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
            if not p.exists():
                raise PolicyError(f"policy file not found: {p}")
        try:
            card = json.loads(read_text(js, MAX_CARD_BYTES, "policy card"))
        except RldwaError as exc:
            raise PolicyError(str(exc)) from None
        except json.JSONDecodeError as exc:
            raise PolicyError(f"cannot read policy card {js}: {exc}") from None
        if not isinstance(card, dict):
            raise PolicyError(f"policy card {js} is not a JSON object")
        missing = [f for f in CARD_FIELDS if f not in card]
        if missing:
            raise PolicyError(f"policy card {js} lacks field {missing[0]!r}")
        if card["format"] != FORMAT:
            raise PolicyError(f"policy card {js}: format {short(card['format'])} is not "
                              f"{FORMAT!r}")
        if card["version"] != VERSION:
            raise PolicyError(f"policy card {js}: unsupported version {short(card['version'])}")
        arch, _, size, scale = _check_card(card, js)
        try:
            check_regular_file(npz, MAX_POLICY_ARRAY_BYTES, "policy weights")
            if _sha256(npz) != card["weights_sha256"]:
                raise PolicyError(f"policy weights {npz} do not match their card (sha256 "
                                  f"differs)")
            claimed = npz_header_bytes(npz, MAX_POLICY_ARRAY_BYTES, "policy weights")
        except RldwaError as exc:
            raise PolicyError(str(exc)) from None
        expected = _expected_shapes(arch, size)
        for key, (shape, _) in claimed.items():
            if key in expected and shape != expected[key]:  # before anything is allocated
                raise PolicyError(f"policy weights {npz}: array {key!r} has shape {shape}, "
                                  f"expected {expected[key]}")
        try:
            arrays = load_npz(npz, MAX_POLICY_ARRAY_BYTES, "policy weights")
        except RldwaError as exc:
            raise PolicyError(str(exc)) from None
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
        if obs_size is not None and obs_size != size:
            raise PolicyError(f"policy {npz} takes {size} inputs, expected {obs_size}")
        return cls(layers, mu, scale, card)


#: Inputs summed into one float32 partial sum before it is added to the total (see _dense).
BLOCK = 64


@njit_cached(error_model="numpy")
def _dense(x: np.ndarray, w: np.ndarray, b: np.ndarray, relu: bool) -> np.ndarray:
    """``x @ w + b`` (then ReLU with ``np.maximum``'s NaN rule) in float32.

    Each output sums its inputs in order in blocks of :data:`BLOCK` (a partial sum per block,
    added to the total in block order): one pass over the weights for all rows, vectorised over
    the outputs, and a rounding error like BLAS's blocked sums (a single running sum over 512
    inputs is ~2x less accurate).
    """
    rows = x.shape[0]
    m, n = w.shape
    total = np.zeros((rows, n), np.float32)
    part = np.empty((rows, n), np.float32)
    for k0 in range(0, m, BLOCK):
        part[:, :] = 0.0
        for k in range(k0, min(m, k0 + BLOCK)):
            wk = w[k]
            for i in range(rows):
                xk = x[i, k]
                o = part[i]
                for j in range(n):
                    o[j] += xk * wk[j]
        for i in range(rows):
            for j in range(n):
                total[i, j] += part[i, j]
    zero = np.float32(0.0)
    for i in range(rows):
        o = total[i]
        for j in range(n):
            v = o[j] + b[j]
            if relu and not (v > zero or v != v):  # np.maximum(v, 0): NaN stays, -0 -> +0
                v = zero
            o[j] = v
    return total


@njit_cached(error_model="numpy")
def _forward(x: np.ndarray, ws: tuple, bs: tuple, n_hidden: int, mu_w: np.ndarray,
             mu_b: np.ndarray) -> np.ndarray:
    """The actor's pre-tanh mean for rows ``x`` (float32, C order): ``n_hidden`` ReLU layers."""
    h = x
    for i in range(n_hidden):
        h = _dense(h, ws[i], bs[i], True)
    return _dense(h, mu_w, mu_b, False)


def forward_sequential_reference(policy: NumpyPolicy, obs: np.ndarray) -> np.ndarray:
    """:func:`_forward` in NumPy float32, the same order of operations (tests compare with ``==``).

    Returns the pre-tanh mean, shape (B, 1), for rows ``obs`` (B, n).
    """
    h = np.asarray(obs, np.float32).reshape(-1, policy.obs_size)
    layers = [(w, b, True) for w, b in zip(policy._w, policy._b, strict=True)]
    for w, b, relu in [*layers, (policy._mu_w, policy._mu_b, False)]:
        acc = np.zeros((h.shape[0], w.shape[1]), np.float32)
        for k0 in range(0, w.shape[0], BLOCK):
            part = np.zeros_like(acc)
            for k in range(k0, min(w.shape[0], k0 + BLOCK)):
                part = part + h[:, k:k + 1] * w[k]
            acc = acc + part
        acc = acc + b
        h = np.maximum(acc, np.float32(0.0)) if relu else acc
    return h


#: Bounds of a policy file (the shipped one: 3 inputs, 512/256/256, a card of ~10 kB).
MAX_CARD_BYTES = 4 * 1024 * 1024
MAX_POLICY_ARRAY_BYTES = 256 * 1024 * 1024
MAX_LAYERS = 16
MAX_WIDTH = 65536
MAX_ACTION_SCALE = 100.0
#: Bound of the card's ``inference.feedforward.gain`` (the line-of-sight rate's gain, 1).
MAX_FEEDFORWARD_GAIN = 10.0


def valid_feedforward_gain(gain: Any) -> bool:
    """Whether ``gain`` is a feedforward gain a card or ``rldwa train`` may carry: a finite
    number (not a bool) within +-:data:`MAX_FEEDFORWARD_GAIN`."""
    return (isinstance(gain, (int, float)) and not isinstance(gain, bool) and math.isfinite(gain)
            and abs(gain) <= MAX_FEEDFORWARD_GAIN)


def _expected_shapes(arch: list[int], size: int) -> dict[str, tuple[int, ...]]:
    out: dict[str, tuple[int, ...]] = {}
    fan_in = size
    for i, width in enumerate(arch):
        out[f"w{i}"], out[f"b{i}"] = (width, fan_in), (width,)
        fan_in = width
    out["mu_w"], out["mu_b"] = (1, fan_in), (1,)
    return out


def _check_card(card: dict[str, Any], js: Path) -> tuple[list[int], dict[str, Any], int, float]:
    """The card's ``net_arch``, ``obs``, input size and ``action.scale``, each checked."""
    from rldwa.control.observation import OBS_KINDS, obs_spec

    def bad(field: str, want: str, got: Any) -> PolicyError:
        return PolicyError(f"policy card {js}: {field} must be {want}, got {short(got)}")

    arch = card["net_arch"]
    if not (isinstance(arch, list) and 1 <= len(arch) <= MAX_LAYERS and all(
            isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_WIDTH
            for n in arch)):
        raise bad("net_arch", f"a list of 1-{MAX_LAYERS} widths in [1, {MAX_WIDTH}]", arch)
    obs = card["obs"]
    if not isinstance(obs, dict):
        raise bad("obs", "an object", obs)
    kind = obs.get("kind")
    if kind not in OBS_KINDS:
        raise bad("obs.kind", f"one of {', '.join(OBS_KINDS)}", kind)
    size = obs_spec(kind).size
    if obs.get("size") != size:
        raise bad("obs.size", f"{size} for obs.kind {kind}", obs.get("size"))
    for key in ("low", "high"):
        v = obs.get(key)
        if not (isinstance(v, list) and len(v) == size and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in v)):
            raise bad(f"obs.{key}", f"a list of {size} finite numbers", v)
    if any(lo > hi for lo, hi in zip(obs["low"], obs["high"], strict=True)):
        raise bad("obs.low", "at most obs.high element by element", obs["low"])
    names = obs.get("names")
    if not (isinstance(names, list) and len(names) == size
            and all(isinstance(n, str) for n in names)):
        raise bad("obs.names", f"a list of {size} strings", names)
    action = card["action"]
    scale = action.get("scale") if isinstance(action, dict) else None
    if not (isinstance(scale, (int, float)) and not isinstance(scale, bool)
            and math.isfinite(scale) and 0 < scale <= MAX_ACTION_SCALE):
        raise bad("action.scale", f"a number in (0, {MAX_ACTION_SCALE:g}] rad/s", scale)
    if not isinstance(card["weights_sha256"], str):
        raise bad("weights_sha256", "a hex string", card["weights_sha256"])
    inference = card.get("inference", {})
    if not isinstance(inference, dict):
        raise bad("inference", "an object", inference)
    if not isinstance(inference.get("mirror", False), bool):
        raise bad("inference.mirror", "true or false", inference.get("mirror"))
    ff = inference.get("feedforward", {})
    gain = ff.get("gain") if isinstance(ff, dict) else None
    if "feedforward" in inference and not valid_feedforward_gain(gain):
        raise bad("inference.feedforward", "an object with a gain in "
                  f"[-{MAX_FEEDFORWARD_GAIN:g}, {MAX_FEEDFORWARD_GAIN:g}]", ff)
    return list(arch), obs, size, float(scale)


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
