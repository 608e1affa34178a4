"""Echo control: estimate the contralateral (prosthetic-side) ankle-foot angle from the intact side.

AVSPA (Sun, He, Vujaklija), §III.C.2.2 and §IV.E: the left ankle-foot angle, sampled at 80 Hz,
is cut into sliding windows of 40 samples (stride 1) and fed to an MLP with two fully connected
hidden layers of 128 units, ReLU and 10 % dropout; the measured right angle is the label.  The
estimated angle drives the prosthesis, and the target stiffness is a linear function of it.

Everything here is pure numpy (the paper's controller is a Raspberry Pi 4B; no deep-learning
framework is a dependency): windowing, the MLP with Adam and early stopping, the two baselines
(half-stride phase shift, ridge regression), the chronological split and the streaming
:class:`EchoController`.  File I/O lives in :mod:`gaitlab.stages.echo`.

Angles are in rad throughout (ankle-foot angle, dorsiflexion +); rates in Hz.

Differences to the original implementation
------------------------------------------
* The paper gives no optimiser, loss, batch size or stopping rule; gaitlab uses Adam (lr 1e-3),
  mean squared error on standardised targets, batches of 64 and early stopping on a chronological
  validation split (last 15 % of the training windows, patience 30 epochs).
* The paper predicts the concurrent right angle; ``horizon`` > 0 optionally predicts ahead.
* Windows are causal: the window ending at sample t (inputs t−39 … t) predicts the target at
  t + horizon, as a streaming controller can.
* Optional training recipes (all off in ``EchoConfig()``; the default ``"treadmill"`` preset turns on
  the mirror and a seed ensemble of 3; the network stays the paper's): mirrored and
  time-warped training windows, removal of idle (standing) windows, L2, a plateau learning-rate
  schedule, seed ensembles and a refit on all training windows (:class:`EchoConfig`,
  :func:`training_set`).  :func:`score_recipe` scores a recipe on a validation part of the training
  data; :func:`window_sweep` measures the test RMSE against the window length.  What they achieve on
  xsens_opensense and the addbiomechanics treadmill trials is in docs/methods/echo.md.
* :func:`oracle_estimates` and :func:`other_side_template` are references for the floor measurement
  (they know the target's own stride timing, or place a typical stride by the other ankle's), not
  estimators.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

#: AVSPA (Sun, He, Vujaklija), §IV.E: RMSE of the ANN-estimated right ankle-foot angle, degrees.
RMSE_DEG_AVSPA = 1.8
#: AVSPA §IV.E: the same RMSE as a percentage of the ankle-foot angle range ("about 6 %").
RMSE_PCT_RANGE_AVSPA = 6.0
#: AVSPA §III.C.2.2: sampling rate of the Xsens MTw Awinda ankle-foot angles, Hz.
RATE_AVSPA = 80.0
#: AVSPA §III.C.2.2: sliding window length (samples, stride 1).
WINDOW_AVSPA = 40
#: AVSPA §III.C.2.2: two fully connected hidden layers of 128 nodes.
HIDDEN_AVSPA = (128, 128)
#: AVSPA §III.C.2.2: dropout rate.
DROPOUT_AVSPA = 0.1
#: Version of the model-file layout written by :meth:`EchoMLP.to_arrays` / :meth:`EchoMLP.meta`
#: (2: ensemble members ``member{k}_param_{i}`` and the augmentation fields of the config; version-1
#: files — a single network — are still read).
MODEL_FORMAT_VERSION = 2
READABLE_FORMAT_VERSIONS = (1, 2)


@contextlib.contextmanager
def single_thread_blas() -> Iterator[None]:
    """Limit BLAS to one thread (if threadpoolctl is installed).

    The matrices here are small (64 x 128): a multi-threaded BLAS spends more time synchronising
    than computing — measured 2.2 ms vs 0.47 ms per training batch on 2 busy cores.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn, optional here
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


# ---------------------------------------------------------------------------------------- windows
def make_windows(x: np.ndarray, y: np.ndarray | None, window: int, horizon: int = 0,
                 start: int = 0, stop: int | None = None) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Causal sliding windows (stride 1) lying entirely inside ``[start, stop)``.

    Parameters
    ----------
    x
        ``(n,)`` input-side angle, rad.
    y
        ``(n,)`` contralateral angle, rad (or None).
    window, horizon
        Window length and how many samples ahead the target lies.
    start, stop
        Sample range that both the window's inputs and its target must lie in.

    Returns
    -------
    X, Y, t
        ``X (m, window)`` inputs x[t−window+1 … t]; ``Y (m,)`` targets y[t + horizon] (None if ``y``
        is None); ``t (m,)`` index of each window's last input sample.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    stop = n if stop is None else min(stop, n)
    t = np.arange(start + window - 1, stop - horizon)
    if t.size == 0:
        return np.empty((0, window)), (None if y is None else np.empty(0)), t
    X = np.lib.stride_tricks.sliding_window_view(x, window)[t - window + 1]
    Y = None if y is None else np.asarray(y, dtype=float)[t + horizon]
    return np.ascontiguousarray(X), Y, t


@dataclass(frozen=True)
class Split:
    """Chronological split: train on samples ``[0, n_train)``, test on ``[n_train, n)``."""

    n: int
    n_train: int

    @classmethod
    def chronological(cls, n: int, train_fraction: float) -> Split:
        if not 0.0 < train_fraction <= 1.0:
            raise ValueError(f"train_fraction {train_fraction}; expected in (0, 1]")
        return cls(n=n, n_train=int(np.floor(n * train_fraction)))


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """Root-mean-square difference (same units as the inputs)."""
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


# ------------------------------------------------------------------------------------------- MLP
@dataclass
class EchoConfig:
    """Settings of the echo estimator (all JSON-serialisable).

    Attributes
    ----------
    window, hidden, dropout : AVSPA §III.C.2.2 defaults (40, (128, 128), 0.1).
    horizon : samples ahead to predict (0 = concurrent, as in the paper).
    rate : sampling rate of the series the model expects, Hz.
    input_side : which ankle is the input (``"left"`` in the paper).
    learning_rate, batch_size, max_epochs, patience : Adam and early stopping.
    validation_fraction : last part of the training windows used for early stopping.
    l2 : weight decay on the weights (not biases): ``0.5·l2·Σ‖W‖²/batch`` added to each batch loss
        (scikit-learn's ``alpha`` convention).
    seed : seed of the numpy Generator for initialisation, shuffling and dropout (member k of an
        ensemble uses ``seed + k``).
    lr_decay_patience, lr_decay : plateau schedule — multiply the learning rate by ``lr_decay`` after
        ``lr_decay_patience`` epochs without a new best validation loss (0 = constant rate).
    ensemble : number of networks (seeds ``seed … seed+ensemble−1``) whose outputs are averaged.
    mirror : also train on the other direction (the contralateral window predicting this side) —
        the relation is the same half-stride relation, so the training set doubles
        (:func:`training_set`).
    time_warp : time-scale factors of extra, resampled copies of the fitting part (both sides
        alike; 0.9 = 10 % faster walking), teaching cadence changes (:func:`training_set`).
    idle_deg : training windows whose input and target both move less than this (peak-to-peak,
        degrees) — standing — are left out of training (0 = keep all).
    refit : after early stopping, train a fresh network on all training windows (fitting +
        validation part) for the number of epochs early stopping chose.
    interleaved_validation : early stopping on interleaved blocks of the training part (every
        :data:`VALIDATION_EVERY`-th block of :data:`VALIDATION_BLOCK_S`, windows touching both kinds
        of block dropped; :func:`validation_masks`) instead of its chronological end (False).
    """

    window: int = WINDOW_AVSPA
    hidden: tuple[int, ...] = HIDDEN_AVSPA
    dropout: float = DROPOUT_AVSPA
    horizon: int = 0
    rate: float = RATE_AVSPA
    input_side: str = "left"
    learning_rate: float = 1e-3
    batch_size: int = 64
    max_epochs: int = 400
    patience: int = 30
    validation_fraction: float = 0.15
    l2: float = 0.0
    seed: int = 0
    lr_decay_patience: int = 0
    lr_decay: float = 0.5
    ensemble: int = 1
    mirror: bool = False
    time_warp: tuple[float, ...] = ()
    idle_deg: float = 0.0
    refit: bool = False
    interleaved_validation: bool = False

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        d["time_warp"] = list(self.time_warp)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EchoConfig:
        d = dict(d)
        d["hidden"] = tuple(int(h) for h in d["hidden"])
        d["time_warp"] = tuple(float(f) for f in d.get("time_warp", ()))
        return cls(**d)

    def fit_split(self, m: int) -> tuple[int, int]:
        """``(n_fit, n_val)`` of ``m`` chronological training windows: the last ``validation_fraction``
        validate, after a gap of ``window − 1 + horizon`` windows so that no validation input or
        target is shared with the fitting part."""
        n_val = int(round(self.validation_fraction * m))
        gap = self.window - 1 + self.horizon
        return (m - n_val - gap if n_val > 0 else m), n_val


#: Chronological training part of a recording (first 70 %); a gaitlab choice — AVSPA gives no split.
TRAIN_FRACTION = 0.7
#: Interleaved early-stopping blocks (``EchoConfig.interleaved_validation``): block length, s (about two
#: strides of the treadmill trials), and every how many blocks one validates (the block at index
#: ``VALIDATION_EVERY // 2`` of each cycle: 6–8 s, 18–20 s, ...; 1/6 of the samples).  gaitlab choices,
#: measured in docs/methods/echo.md ("Adding information").
VALIDATION_BLOCK_S = 2.0
VALIDATION_EVERY = 6

#: Window of the ``"treadmill"`` preset, samples at 80 Hz (0.625 s, about 0.6 of a 1.05 s stride):
#: the shortest window of the measured optimum on the addbiomechanics trials (docs/methods/echo.md,
#: "Treadmill study": within-trial median RMSE 2.36° at 40 samples, 1.97° at 50, 2.03° at 60).
WINDOW_TREADMILL = 50

#: Seed-ensemble size of the ``"treadmill"`` preset: the mean of 3 networks (seeds 0-2) against one
#: (docs/methods/echo.md, "Seed ensembles and the floor"; ``python -m bench.bench_echo --ensemble-study``):
#: within-trial median 2.17 / 2.15 / 2.08° for seeds 0 / 1 / 2 → 2.05°, across trials 2.88-3.10 / 2.75-2.84 /
#: 2.42-2.59° → 2.89 / 2.70 / 2.39°; 5 networks gain nothing more (2.09°; 2.91 / 2.70 / 2.35°).  Controller
#: step 23.8 µs (stacked ensemble, :class:`EchoController`) vs 12.4 µs for one network.
ENSEMBLE_TREADMILL = 3

#: Named estimator settings.  ``"avspa"``: the paper's configuration (AVSPA §III.C.2.2: 40-sample
#: window at 80 Hz, 2 × 128 ReLU, 10 % dropout) with gaitlab's training choices — ``EchoConfig()``.
#: ``"treadmill"``: the same network with the window the measurements chose (:data:`WINDOW_TREADMILL`)
#: and the mirrored pair as extra training windows (``mirror``: for symmetric gait the right → left
#: windows of the training part follow the same half-stride relation; measured on the addbiomechanics
#: trials, seeds 0–2: within-trial median 2.25 → 2.13°, across trials 3.33 / 2.95 / 2.55 → 2.98 / 2.79 /
#: 2.49°; docs/methods/echo.md, "Adding information"), averaged over a seed ensemble of
#: :data:`ENSEMBLE_TREADMILL` networks; the default (:data:`DEFAULT_PRESET`; ``python -m bench.run echo``
#: measures both).
PRESETS: dict[str, EchoConfig] = {
    "avspa": EchoConfig(),
    "treadmill": EchoConfig(window=WINDOW_TREADMILL, mirror=True, ensemble=ENSEMBLE_TREADMILL),
}
DEFAULT_PRESET = "treadmill"


def preset(name: str | None = None, **changes: Any) -> EchoConfig:
    """The :data:`PRESETS` entry ``name`` (default :data:`DEFAULT_PRESET`) with ``changes`` applied.

    Parameters
    ----------
    name
        A key of :data:`PRESETS`, or None for the default.
    **changes
        :class:`EchoConfig` fields to replace.

    Raises ``ValueError`` for an unknown name (the message lists the known ones).
    """
    from dataclasses import replace

    key = DEFAULT_PRESET if name is None else name
    if key not in PRESETS:
        raise ValueError(f"unknown echo preset {key!r}; expected one of {sorted(PRESETS)}")
    return replace(PRESETS[key], **changes)


def init_params(layers: list[int], rng: np.random.Generator) -> list[np.ndarray]:
    """Glorot-uniform weights (bound sqrt(6/(fan_in+fan_out)), as scikit-learn) and zero biases.

    Returns ``[W0, b0, W1, b1, ...]`` with ``W_k`` of shape ``(layers[k], layers[k+1])``.
    """
    params = []
    for fan_in, fan_out in zip(layers[:-1], layers[1:], strict=True):
        bound = np.sqrt(6.0 / (fan_in + fan_out))
        params.append(rng.uniform(-bound, bound, (fan_in, fan_out)))
        params.append(np.zeros(fan_out))
    return params


def forward(params: list[np.ndarray], X: np.ndarray, masks: list[np.ndarray] | None = None,
            ) -> tuple[np.ndarray, list[np.ndarray]]:
    """MLP forward pass on standardised inputs.

    Parameters
    ----------
    params
        ``[W0, b0, ..., WL, bL]``.
    X
        ``(m, window)`` standardised inputs.
    masks
        Inverted-dropout masks per hidden layer (``(m, units)``, entries 0 or 1/(1−p)), or None.

    Returns
    -------
    out, acts
        ``(m,)`` standardised output and the hidden activations (after ReLU and dropout).
    """
    h = X
    acts = []
    n_hidden = len(params) // 2 - 1
    for k in range(n_hidden):
        h = np.maximum(h @ params[2 * k] + params[2 * k + 1], 0.0)
        if masks is not None:
            h = h * masks[k]
        acts.append(h)
    out = h @ params[-2] + params[-1]
    return out[:, 0], acts


def loss_and_grad(params: list[np.ndarray], X: np.ndarray, y: np.ndarray, masks: list[np.ndarray] | None = None,
                  l2: float = 0.0) -> tuple[float, list[np.ndarray]]:
    """Loss ``0.5·mean((out − y)²) + 0.5·l2·Σ‖W‖²/m`` and its gradient (backpropagation).

    ``X`` (m, window) and ``y`` (m,) are standardised; ``masks`` as in :func:`forward`.
    """
    m = X.shape[0]
    out, acts = forward(params, X, masks)
    err = out - y
    loss = 0.5 * float(np.mean(err ** 2))
    weights = params[0::2]
    if l2:
        loss += 0.5 * l2 * sum(float(np.sum(W * W)) for W in weights) / m
    grads: list[np.ndarray] = [np.empty(0)] * len(params)
    delta = (err / m)[:, None]
    n_hidden = len(acts)
    for k in range(n_hidden, -1, -1):
        a_prev = X if k == 0 else acts[k - 1]
        grads[2 * k] = a_prev.T @ delta + (l2 / m) * params[2 * k]
        grads[2 * k + 1] = delta.sum(axis=0)
        if k > 0:
            delta = delta @ params[2 * k].T
            # ReLU and dropout: the activation is relu(z)·mask, so d/dz = mask where z > 0
            delta = delta * (acts[k - 1] > 0)
            if masks is not None:
                delta = delta * masks[k - 1]
    return loss, grads


class EchoMLP:
    """Numpy MLP estimator of the contralateral ankle angle from a window of the input side.

    Parameters are set in ``__init__`` (an :class:`EchoConfig`); :meth:`fit` learns; results end in
    ``_``.

    Attributes
    ----------
    params_ : list of arrays ``[W0, b0, W1, b1, W2, b2]`` (standardised units).
    x_mean_, x_std_ : input standardisation (scalars, rad) — one signal, so one mean and SD.
    y_mean_, y_std_ : target standardisation (rad).
    history_ : ``{"train": [...], "val": [...]}`` loss per epoch (standardised MSE/2, dropout off).
    best_epoch_, n_epochs_ : epoch of the kept weights and epochs run.
    """

    def __init__(self, config: EchoConfig | None = None):
        self.config = config or EchoConfig()

    # ---------------------------------------------------------------- training
    def fit(self, X: np.ndarray, y: np.ndarray, progress: Any = None,
            extra: tuple[np.ndarray, np.ndarray] | None = None,
            validation: tuple[np.ndarray, np.ndarray] | None = None) -> EchoMLP:
        """See :meth:`_fit`; runs with a single BLAS thread (:func:`single_thread_blas`)."""
        with single_thread_blas():
            return self._fit(X, y, progress, extra, validation)

    def _fit(self, X: np.ndarray, y: np.ndarray, progress: Any = None,
             extra: tuple[np.ndarray, np.ndarray] | None = None,
             validation: tuple[np.ndarray, np.ndarray] | None = None) -> EchoMLP:
        """Train on chronologically ordered stride-1 windows ``X (m, window)`` (rad) and targets ``y (m,)``.

        The split of :meth:`EchoConfig.fit_split`: the last ``validation_fraction`` of the windows is
        the early-stopping set.  ``progress(epoch, max_epochs)`` is called after each epoch if given.

        ``validation = (Xv (k, window), yv (k,))`` (rad): an early-stopping set chosen by the caller
        (:func:`fit_recordings`: the held-back end of each recording); then every window of ``X`` fits.

        ``extra = (X2 (k, window), y2 (k,))``: additional fitting windows (rad), e.g. mirrored or
        time-warped copies built by :func:`training_set`; the caller guarantees they come from the
        fitting part only (never from the validation part).  Validation uses ``X``/``y`` only.  The
        config's ``mirror``/``time_warp`` describe how ``extra`` was built; ``fit`` itself uses
        whatever it is given (``n_extra_`` records how many).
        """
        cfg = self.config
        X = np.asarray(X, dtype=float)
        y = np.asarray(y, dtype=float)
        if X.ndim != 2 or X.shape[1] != cfg.window or y.shape != (X.shape[0],):
            raise ValueError(f"X {X.shape} / y {y.shape}; expected (m, {cfg.window}) / (m,)")
        Xe = np.empty((0, cfg.window)) if extra is None else np.asarray(extra[0], dtype=float)
        ye = np.empty(0) if extra is None else np.asarray(extra[1], dtype=float)
        if Xe.ndim != 2 or Xe.shape[1] != cfg.window or ye.shape != (Xe.shape[0],):
            raise ValueError(f"extra windows {Xe.shape} / {ye.shape}; expected (k, {cfg.window}) / (k,)")
        m = X.shape[0]
        if validation is None:
            n_fit, n_val = cfg.fit_split(m)
            X_val, y_val = X[m - n_val:], y[m - n_val:]
            X_rest, y_rest = X[n_fit:], y[n_fit:]  # validation part and the gap before it (for refit)
        else:
            X_val, y_val = (np.asarray(v, dtype=float) for v in validation)
            if X_val.ndim != 2 or X_val.shape[1] != cfg.window or y_val.shape != (X_val.shape[0],):
                raise ValueError(f"validation windows {X_val.shape} / {y_val.shape}; expected (k, {cfg.window}) / (k,)")
            n_fit, n_val = m, X_val.shape[0]
            X_rest, y_rest = X_val, y_val
        if n_fit < 2 * cfg.batch_size // 4 or (n_val > 0 and n_val < 10):
            raise ValueError(f"{m} windows are too few to train (fit {n_fit}, validation {n_val})")
        Xf_raw, yf_raw = np.concatenate([X[:n_fit], Xe]), np.concatenate([y[:n_fit], ye])
        self.x_mean_ = float(np.mean(Xf_raw[:, -1]))
        self.x_std_ = float(np.std(Xf_raw[:, -1])) or 1.0
        self.y_mean_ = float(np.mean(yf_raw))
        self.y_std_ = float(np.std(yf_raw)) or 1.0
        Xf = (Xf_raw - self.x_mean_) / self.x_std_
        yf = (yf_raw - self.y_mean_) / self.y_std_
        if n_val > 0:
            Xv, yv = (X_val - self.x_mean_) / self.x_std_, (y_val - self.y_mean_) / self.y_std_
        else:
            Xv, yv = Xf, yf
        members, infos = [], []
        for k in range(max(1, cfg.ensemble)):
            params, info = self._train_member(Xf, yf, Xv, yv, cfg.seed + k, progress)
            if cfg.refit and n_val > 0:
                # all training windows (the validation part too) for the chosen number of epochs
                Xa = np.concatenate([Xf, (X_rest - self.x_mean_) / self.x_std_])
                ya = np.concatenate([yf, (y_rest - self.y_mean_) / self.y_std_])
                params, _ = self._train_member(Xa, ya, None, None, cfg.seed + k, None,
                                               epochs=max(1, info["best_epoch"]))
            members.append(params)
            infos.append(info)
        self.members_ = members
        self.params_ = members[0]
        self.best_epoch_ = infos[0]["best_epoch"]
        self.n_epochs_ = infos[0]["n_epochs"]
        self.history_ = infos[0]["history"]
        self.member_epochs_ = [[i["best_epoch"], i["n_epochs"]] for i in infos]
        self.n_fit_, self.n_val_, self.n_extra_ = n_fit, n_val, int(Xe.shape[0])
        return self

    def _train_member(self, Xf: np.ndarray, yf: np.ndarray, Xv: np.ndarray | None, yv: np.ndarray | None,
                      seed: int, progress: Any, epochs: int | None = None) -> tuple[list[np.ndarray], dict[str, Any]]:
        """Adam with early stopping for one ensemble member (standardised data); returns (params, info).

        ``epochs`` given (and ``Xv`` None): train exactly that many epochs, no early stopping.
        """
        cfg = self.config
        rng = np.random.default_rng(seed)
        n_fit = Xf.shape[0]
        params = init_params([cfg.window, *cfg.hidden, 1], rng)
        mom = [np.zeros_like(p) for p in params]
        vel = [np.zeros_like(p) for p in params]
        b1, b2, eps = 0.9, 0.999, 1e-8
        step = 0
        lr = cfg.learning_rate
        best = (np.inf, 0, [p.copy() for p in params])
        since_drop = 0
        hist: dict[str, list[float]] = {"train": [], "val": []}
        keep = 1.0 - cfg.dropout
        epoch = 0
        for epoch in range(1, (epochs or cfg.max_epochs) + 1):
            order = rng.permutation(n_fit)
            for s in range(0, n_fit, cfg.batch_size):
                idx = order[s:s + cfg.batch_size]
                masks = None
                if cfg.dropout > 0:
                    masks = [(rng.random((idx.size, h)) < keep) / keep for h in cfg.hidden]
                _, grads = loss_and_grad(params, Xf[idx], yf[idx], masks, cfg.l2)
                step += 1
                lr_t = lr * np.sqrt(1 - b2 ** step) / (1 - b1 ** step)
                for p, g, mo, ve in zip(params, grads, mom, vel, strict=True):
                    mo *= b1
                    mo += (1 - b1) * g
                    ve *= b2
                    ve += (1 - b2) * g * g
                    p -= lr_t * mo / (np.sqrt(ve) + eps)
            if epochs is not None:
                continue
            tr = 0.5 * float(np.mean((forward(params, Xf)[0] - yf) ** 2))
            va = 0.5 * float(np.mean((forward(params, Xv)[0] - yv) ** 2))
            hist["train"].append(tr)
            hist["val"].append(va)
            if va < best[0] - 1e-12:
                best = (va, epoch, [p.copy() for p in params])
            if progress is not None:
                progress(epoch, cfg.max_epochs)
            if epoch - best[1] >= cfg.patience:
                break
            since_drop = since_drop + 1 if epoch > best[1] else 0
            if cfg.lr_decay_patience and since_drop >= cfg.lr_decay_patience:
                lr *= cfg.lr_decay  # plateau schedule: reduce the step size when validation stalls
                since_drop = 0
        if epochs is not None:
            return params, {"best_epoch": epoch, "n_epochs": epoch, "history": hist}
        return best[2], {"best_epoch": best[1], "n_epochs": epoch, "history": hist}

    # -------------------------------------------------------------- prediction
    def predict(self, X: np.ndarray) -> np.ndarray:
        """Contralateral angle (rad) for windows ``X (m, window)`` of the input side (rad); dropout off."""
        Xs = (np.asarray(X, dtype=float) - self.x_mean_) / self.x_std_
        members = getattr(self, "members_", None) or [self.params_]
        out = np.mean([forward(p, Xs)[0] for p in members], axis=0)
        return out * self.y_std_ + self.y_mean_

    # ------------------------------------------------------------ persistence
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Weights and normalisation as plain float arrays (for ``np.savez``, no pickling)."""
        out = {f"param_{i}": p for i, p in enumerate(self.params_)}
        for k, member in enumerate(getattr(self, "members_", [self.params_])[1:], start=1):
            out.update({f"member{k}_param_{i}": p for i, p in enumerate(member)})
        out["normalisation"] = np.array([self.x_mean_, self.x_std_, self.y_mean_, self.y_std_])
        out["format_version"] = np.array([MODEL_FORMAT_VERSION])
        # the config travels with the weights too (UTF-8 bytes of its JSON), so the npz is self-contained
        out["config_json"] = np.frombuffer(self.config_json().encode("utf-8"), dtype=np.uint8)
        return out

    def meta(self) -> dict[str, Any]:
        """Config, normalisation and training summary as a JSON-serialisable dict."""
        return {"format_version": MODEL_FORMAT_VERSION, "config": self.config.to_dict(),
                "normalisation": {"x_mean": self.x_mean_, "x_std": self.x_std_, "y_mean": self.y_mean_,
                                  "y_std": self.y_std_},
                "n_params": len(self.params_), "n_members": len(getattr(self, "members_", [self.params_])),
                "best_epoch": self.best_epoch_, "n_epochs": self.n_epochs_, "n_fit": self.n_fit_, "n_val": self.n_val_,
                "n_extra": getattr(self, "n_extra_", 0), "member_epochs": getattr(self, "member_epochs_", None)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> EchoMLP:
        """Rebuild a trained model from :meth:`to_arrays` / :meth:`meta` output.

        Raises ``ValueError`` (the caller names the file) on a format or shape mismatch.
        """
        fv = int(np.asarray(arrays.get("format_version", [-1])).ravel()[0])
        if fv not in READABLE_FORMAT_VERSIONS or meta.get("format_version") != fv:
            raise ValueError(f"model format_version {fv}/{meta.get('format_version')}; expected one of "
                             f"{list(READABLE_FORMAT_VERSIONS)} in both files")
        model = cls(EchoConfig.from_dict(meta["config"]))
        cfg = model.config
        if "config_json" in arrays:
            packed = json.loads(np.asarray(arrays["config_json"], dtype=np.uint8).tobytes().decode("utf-8"))
            if EchoConfig.from_dict(packed).to_dict() != cfg.to_dict():
                raise ValueError("the config stored in the npz differs from the JSON's; expected the pair "
                                 "written together")
        n = int(meta["n_params"])
        n_members = int(meta.get("n_members", 1))
        if n_members < 1:
            raise ValueError(f"n_members {n_members}; expected >= 1")
        layers = [cfg.window, *cfg.hidden, 1]
        expect = [s for a, b in zip(layers[:-1], layers[1:], strict=True) for s in ((a, b), (b,))]
        members = []
        for k in range(n_members):
            key = "param_{}" if k == 0 else f"member{k}_param_{{}}"
            params = [np.asarray(arrays[key.format(i)], dtype=float) for i in range(n)]
            if [p.shape for p in params] != expect:
                raise ValueError(f"weight shapes {[p.shape for p in params]}; expected {expect}")
            if not all(np.all(np.isfinite(p)) for p in params):
                raise ValueError("non-finite weights")
            members.append(params)
        model.params_ = members[0]
        model.members_ = members
        model.x_mean_, model.x_std_, model.y_mean_, model.y_std_ = (float(v) for v in arrays["normalisation"])
        model.best_epoch_, model.n_epochs_ = meta.get("best_epoch"), meta.get("n_epochs")
        model.n_fit_, model.n_val_, model.n_extra_ = meta.get("n_fit"), meta.get("n_val"), meta.get("n_extra", 0)
        model.member_epochs_ = meta.get("member_epochs")
        model.history_ = {}
        return model

    def config_json(self) -> str:
        return json.dumps(self.config.to_dict(), sort_keys=True)


# ------------------------------------------------------------------------------------- baselines
def stride_period(x: np.ndarray, rate: float, min_s: float = 0.6, max_s: float = 2.0) -> float:
    """Stride period (s) of a gait signal: lag of the highest autocorrelation peak in [min_s, max_s].

    ``x`` (n,) any units, uniformly sampled at ``rate`` Hz.  Raises ``ValueError`` when no peak exists.
    """
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = x.size
    lo, hi = int(np.ceil(min_s * rate)), min(int(np.floor(max_s * rate)), n - 2)
    if hi <= lo + 2:
        raise ValueError(f"{n} samples are too few to find a stride period in {min_s}-{max_s} s")
    f = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n]
    ac = ac / (ac[0] or 1.0) * n / (n - np.arange(n))  # unbiased
    seg = ac[lo:hi + 1]
    peaks = np.flatnonzero((seg[1:-1] > seg[:-2]) & (seg[1:-1] >= seg[2:])) + 1
    if peaks.size == 0:
        raise ValueError("no autocorrelation peak in the stride range")
    k = lo + int(peaks[np.argmax(seg[peaks])])
    # parabolic refinement of the peak
    a, b, c = ac[k - 1], ac[k], ac[k + 1]
    den = a - 2 * b + c
    frac = 0.5 * (a - c) / den if den != 0 else 0.0
    return (k + float(np.clip(frac, -0.5, 0.5))) / rate


def phase_shift_predict(x: np.ndarray, t: np.ndarray, period_s: float, rate: float, horizon: int = 0) -> np.ndarray:
    """Half-stride phase-shift baseline: ŷ(t + h) = x(t + h − T/2), linearly interpolated.

    ``x`` (n,) input-side angle (rad); ``t`` indices of the windows' last samples; returns rad.
    Requires ``t + h − T/2·rate ≥ 0`` (true for test windows after the training part).
    """
    tau = t + horizon - 0.5 * period_s * rate
    if np.any(tau < 0):
        raise ValueError("phase shift reaches before the start of the recording")
    return np.interp(tau, np.arange(len(x)), x)


@dataclass
class RidgeWindows:
    """Ridge regression on the same standardised windows (closed form).

    ``alpha`` is chosen from ``alphas`` on the same chronological validation split as the MLP.
    Attributes ``coef_``, ``intercept_`` (standardised units), ``alpha_``.
    """

    alphas: tuple[float, ...] = tuple(10.0 ** np.arange(-3, 4))
    validation_fraction: float = 0.15
    gap: int = 39

    def fit(self, X: np.ndarray, y: np.ndarray,
            validation: tuple[np.ndarray, np.ndarray] | None = None) -> RidgeWindows:
        """Fit on windows ``X (m, window)`` / targets ``y (m,)`` (rad); ``validation`` as :meth:`EchoMLP.fit`."""
        if validation is not None:
            Xv, yv = (np.asarray(v, dtype=float) for v in validation)
            k = Xv.shape[0]
            X, y = np.concatenate([np.asarray(X, dtype=float), Xv]), np.concatenate([np.asarray(y, dtype=float), yv])
            m, n_val, n_fit = X.shape[0], k, X.shape[0] - k
        else:
            m = X.shape[0]
            n_val = int(round(self.validation_fraction * m))
            n_fit = m - n_val - self.gap
        self.x_mean_, self.x_std_ = float(np.mean(X[:n_fit, -1])), float(np.std(X[:n_fit, -1])) or 1.0
        self.y_mean_, self.y_std_ = float(np.mean(y[:n_fit])), float(np.std(y[:n_fit])) or 1.0
        Xs, ys = (X - self.x_mean_) / self.x_std_, (y - self.y_mean_) / self.y_std_

        def solve(A, b, alpha):
            Am, bm = A.mean(axis=0), b.mean()
            Ac = A - Am
            w = np.linalg.solve(Ac.T @ Ac + alpha * np.eye(A.shape[1]), Ac.T @ (b - bm))
            return w, bm - Am @ w

        scores = []
        for a in self.alphas:
            w, c = solve(Xs[:n_fit], ys[:n_fit], a)
            scores.append(np.mean((Xs[m - n_val:] @ w + c - ys[m - n_val:]) ** 2))
        self.alpha_ = float(self.alphas[int(np.argmin(scores))])
        self.coef_, self.intercept_ = solve(Xs, ys, self.alpha_)
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        Xs = (np.asarray(X, dtype=float) - self.x_mean_) / self.x_std_
        return (Xs @ self.coef_ + self.intercept_) * self.y_std_ + self.y_mean_

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Coefficients and normalisation as float arrays (stored beside the MLP weights)."""
        return {"ridge_coef": self.coef_, "ridge_state": np.array([self.intercept_, self.alpha_, self.x_mean_,
                                                                   self.x_std_, self.y_mean_, self.y_std_])}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> RidgeWindows:
        r = cls()
        r.coef_ = np.asarray(arrays["ridge_coef"], dtype=float)
        r.intercept_, r.alpha_, r.x_mean_, r.x_std_, r.y_mean_, r.y_std_ = (
            float(v) for v in arrays["ridge_state"])
        return r


def _warped(x: np.ndarray, speed: float) -> np.ndarray:
    """``x`` (n,) resampled as if walked ``speed`` times as fast (linear interpolation)."""
    return np.interp(np.arange(0.0, x.size - 1 + 1e-9, speed), np.arange(x.size), x)


def _active(X: np.ndarray, Yw: np.ndarray, idle_deg: float) -> np.ndarray:
    """Windows in which the input or the target window moves at least ``idle_deg`` (peak-to-peak)."""
    if idle_deg <= 0:
        return np.ones(X.shape[0], dtype=bool)
    thr = np.radians(idle_deg)
    return (np.ptp(X, axis=1) >= thr) | (np.ptp(Yw, axis=1) >= thr)


def validation_masks(t: np.ndarray, config: EchoConfig) -> tuple[np.ndarray, np.ndarray]:
    """Fitting and early-stopping windows among training windows ending at samples ``t`` (m,).

    Chronological (default): :meth:`EchoConfig.fit_split` — the first ``n_fit`` fit, the last
    ``n_val`` validate (none when ``n_val`` is 0).
    ``config.interleaved_validation``: a sample belongs to a validation block when
    ``(sample // (VALIDATION_BLOCK_S·rate)) % VALIDATION_EVERY == VALIDATION_EVERY // 2``; a window
    (inputs ``t − window + 1`` … target ``t + horizon``) validates when all its samples lie in
    validation blocks, fits when none does, and is dropped otherwise — no sample is shared.

    Parameters
    ----------
    t
        ``(m,)`` sample index of each training window's last input (as :func:`make_windows` returns).
    config
        ``window``, ``horizon``, ``rate``, ``validation_fraction``, ``interleaved_validation``.

    Returns
    -------
    fit, val
        Boolean masks of shape ``(m,)``.
    """
    t = np.asarray(t, dtype=int)
    m = t.size
    if not config.interleaved_validation:
        n_fit, n_val = config.fit_split(m)
        idx = np.arange(m)
        return idx < n_fit, idx >= m - n_val if n_val > 0 else np.zeros(m, dtype=bool)
    block = max(1, int(round(VALIDATION_BLOCK_S * config.rate)))
    if m == 0:
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    n = int(t.max()) + config.horizon + 1
    in_val = (np.arange(n) // block) % VALIDATION_EVERY == VALIDATION_EVERY // 2
    cs = np.r_[0, np.cumsum(in_val)]
    lo, hi = t - config.window + 1, t + config.horizon
    k = cs[hi + 1] - cs[lo]
    return k == 0, k == hi - lo + 1


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` of the True runs of a boolean array."""
    d = np.diff(np.r_[0, mask.astype(int), 0])
    return [(int(a), int(b)) for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True)]


def training_set(x: np.ndarray, y: np.ndarray, config: EchoConfig, n_train: int,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Training windows of samples ``[0, n_train)`` and the augmentation the config asks for.

    Parameters
    ----------
    x, y
        ``(n,)`` input-side and contralateral ankle-foot angles, rad.
    config
        ``window``, ``horizon``, ``idle_deg``, ``mirror``, ``time_warp``, ``validation_fraction``.
    n_train
        Samples available for training.

    Returns
    -------
    X, Y, t, extra
        The real windows ``X (m, window)``, targets ``Y (m,)`` (rad) and last-input indices ``t``
        (idle windows removed when ``idle_deg`` > 0), and ``extra = (Xe, Ye)`` for
        :meth:`EchoMLP.fit`: mirrored windows (``y`` predicting ``x``) and time-warped copies
        (``time_warp`` speed factors, both directions if ``mirror``).  Extra windows are cut from the
        fitting part only — up to the last target of the fitting windows of
        :meth:`EchoConfig.fit_split`, or the samples of the fitting windows of
        :func:`validation_masks` — so none touches the early-stopping validation part.
    """
    w, h = config.window, config.horizon
    X, Y, t = make_windows(x, y, w, h, 0, n_train)
    Yw, _, _ = make_windows(y, None, w, h, 0, n_train)
    keep = _active(X, Yw, config.idle_deg)
    X, Y, t = X[keep], Y[keep], t[keep]
    empty = (np.empty((0, w)), np.empty(0))
    if t.size == 0:
        return X, Y, t, empty
    n_fit, _ = config.fit_split(t.size)
    if n_fit <= 0 or not (config.mirror or config.time_warp):
        return X, Y, t, empty
    if config.interleaved_validation:
        fit, _ = validation_masks(t, config)
        used = np.zeros(n_train, dtype=bool)
        for a, b in zip(t[fit] - w + 1, t[fit] + h + 1, strict=True):
            used[a:b] = True
        segments = [s for s in _runs(used) if s[1] - s[0] >= w + h]
    else:
        segments = [(int(t[0] - w + 1), int(t[n_fit - 1] + h + 1))]  # samples of the fitting part
    pairs = []
    for lo, hi in segments:
        pairs += [(False, x[lo:hi], y[lo:hi])] + ([(True, y[lo:hi], x[lo:hi])] if config.mirror else [])
    xs, ys = [], []
    for mirrored, a, b in pairs:
        for speed in (((1.0,) if mirrored else ()) + tuple(config.time_warp)):
            aw, bw = (a, b) if speed == 1.0 else (_warped(a, speed), _warped(b, speed))
            Xa, Ya, _ = make_windows(aw, bw, w, h)
            Aw, _, _ = make_windows(bw, None, w, h)
            ok = _active(Xa, Aw, config.idle_deg)
            xs.append(Xa[ok])
            ys.append(Ya[ok])
    if not xs:
        return X, Y, t, empty
    return X, Y, t, (np.concatenate(xs), np.concatenate(ys))


def fit_model(x: np.ndarray, y: np.ndarray, config: EchoConfig, n_train: int,
              progress: Any = None) -> tuple[EchoMLP, np.ndarray, np.ndarray]:
    """Train an :class:`EchoMLP` on samples ``[0, n_train)`` with :func:`training_set`.

    ``x``, ``y`` (n,) rad.  Returns the model and the real training windows ``X``, ``Y`` (rad) for
    the baselines.
    """
    X, Y, t, extra = training_set(x, y, config, n_train)
    ext = extra if extra[0].size else None
    if config.interleaved_validation:
        fit, val = validation_masks(t, config)
        model = EchoMLP(config).fit(X[fit], Y[fit], progress=progress, extra=ext, validation=(X[val], Y[val]))
    else:
        model = EchoMLP(config).fit(X, Y, progress=progress, extra=ext)
    return model, X, Y


def fit_recordings(recordings: list[tuple[np.ndarray, np.ndarray]], config: EchoConfig, n_train: list[int],
                   progress: Any = None) -> tuple[EchoMLP, RidgeWindows, list[dict[str, int]]]:
    """Train one :class:`EchoMLP` (and the ridge baseline) on several recordings.

    Parameters
    ----------
    recordings
        ``[(x (n_i,), y (n_i,)), ...]`` input-side and contralateral angles, rad, all at ``config.rate``.
    config
        Estimator settings.
    n_train
        Samples ``[0, n_train[i])`` of recording ``i`` are available for training.
    progress
        Passed to :meth:`EchoMLP.fit`.

    Notes
    -----
    Windows never cross a recording boundary: each recording is windowed on its own
    (:func:`training_set`) and split chronologically by :meth:`EchoConfig.fit_split` — its last
    ``validation_fraction`` of windows (after a gap) is held back for early stopping — and the
    fitting parts and the held-back parts of all recordings are pooled.  One recording gives
    exactly :func:`fit_model`'s model.

    Returns
    -------
    model, ridge, parts
        ``parts[i] = {"n_windows", "n_fit", "n_val", "n_extra"}`` of recording ``i``.
    """
    if len(recordings) != len(n_train) or not recordings:
        raise ValueError(f"{len(recordings)} recordings and {len(n_train)} training lengths; expected the same, >= 1")
    w, h = config.window, config.horizon
    fit_x, fit_y, val_x, val_y, ext_x, ext_y, parts = [], [], [], [], [], [], []
    for (x, y), n in zip(recordings, n_train, strict=True):
        X, Y, t, extra = training_set(x, y, config, n)
        m = X.shape[0]
        fit, val = validation_masks(t, config)
        n_fit, n_val = int(fit.sum()), int(val.sum())
        if n_fit <= 0:
            raise ValueError(f"{m} training windows in a recording of {len(x)} samples; expected more than "
                             f"{w - 1 + h} (window - 1 + horizon)")
        fit_x.append(X[fit])
        fit_y.append(Y[fit])
        val_x.append(X[val] if n_val > 0 else X[fit])
        val_y.append(Y[val] if n_val > 0 else Y[fit])
        ext_x.append(extra[0])
        ext_y.append(extra[1])
        parts.append({"n_windows": int(m), "n_fit": int(n_fit), "n_val": int(n_val), "n_extra": int(extra[0].shape[0])})
    Xe, ye = np.concatenate(ext_x), np.concatenate(ext_y)
    if len(recordings) == 1 and not config.interleaved_validation:
        X, Y, _, extra = training_set(recordings[0][0], recordings[0][1], config, n_train[0])
        model = EchoMLP(config).fit(X, Y, progress=progress, extra=extra if extra[0].size else None)
        ridge = RidgeWindows(gap=w - 1 + h, validation_fraction=config.validation_fraction).fit(X, Y)
        return model, ridge, parts
    Xf, Yf, Xv, Yv = (np.concatenate(a) for a in (fit_x, fit_y, val_x, val_y))
    model = EchoMLP(config).fit(Xf, Yf, progress=progress, extra=(Xe, ye) if Xe.size else None, validation=(Xv, Yv))
    ridge = RidgeWindows(gap=w - 1 + h, validation_fraction=config.validation_fraction).fit(Xf, Yf, (Xv, Yv))
    return model, ridge, parts


def pooled_scores(results: list[dict[str, Any]]) -> dict[str, Any]:
    """RMSE (degrees) of the ANN and both baselines over the test windows of several evaluations.

    Parameters
    ----------
    results
        Dicts of :func:`evaluate_split`.

    Returns
    -------
    dict
        ``rmse_deg``, ``phase_shift_rmse_deg``, ``ridge_rmse_deg``, ``n_test``, ``median_rmse_deg`` (of the
        per-recording ANN RMSEs), ``n_recordings``.
    """
    y = np.concatenate([r["y_test"] for r in results])

    def deg(key: str) -> float:
        return float(np.degrees(rmse(np.concatenate([r[key] for r in results]), y)))

    return {"rmse_deg": deg("pred"), "phase_shift_rmse_deg": deg("phase"), "ridge_rmse_deg": deg("ridge_pred"),
            "n_test": int(y.size), "median_rmse_deg": float(np.median([r["rmse_deg"] for r in results])),
            "n_recordings": len(results)}


#: Fractions of each recording's training part used for the learning curve (first part, chronologically).
LEARNING_FRACTIONS = (0.125, 0.25, 0.5, 1.0)


def learning_curve(recordings: list[tuple[np.ndarray, np.ndarray]], config: EchoConfig, n_train: list[int],
                   tests: list[tuple[np.ndarray, np.ndarray, Split]] | None = None,
                   fractions: tuple[float, ...] = LEARNING_FRACTIONS) -> dict[str, Any]:
    """Test RMSE of the ANN and both baselines against the amount of training data.

    For each fraction f a model is trained (:func:`fit_recordings`) on the first ``f·n_train[i]``
    samples of every recording, and scored on the **same** test windows: ``tests`` =
    ``[(x, y, split), ...]`` (default: each training recording's part after ``n_train[i]``).
    Angles rad at ``config.rate``.

    Parameters
    ----------
    recordings, config, n_train
        As :func:`fit_recordings`.
    tests
        ``[(x, y, split), ...]`` scored for every fraction (default: the training recordings' test parts).
    fractions
        Parts of each training part, (0, 1].

    Returns
    -------
    dict
        ``rows``: per fraction ``{"fraction", "train_samples", "train_s", "train_strides", "rmse_deg",
        "phase_shift_rmse_deg", "ridge_rmse_deg"}`` (pooled over the tests); strides are counted with
        the stride period of each recording's full training part.
    """
    rate = config.rate
    tests = tests if tests is not None else [(x, y, Split(len(x), n)) for (x, y), n in zip(recordings, n_train,
                                                                                          strict=True)]
    periods = [stride_period(x[:n], rate) for (x, _), n in zip(recordings, n_train, strict=True)]
    rows = []
    for f in fractions:
        n_f = [int(np.floor(f * n)) for n in n_train]
        model, ridge, _ = fit_recordings(recordings, config, n_f)
        # same test windows and stride periods for every fraction: the phase shift does not change
        res = [evaluate_split(x, y, rate, config, split, model=model, ridge=ridge) for x, y, split in tests]
        pooled = pooled_scores(res)
        rows.append({"fraction": float(f), "train_samples": int(sum(n_f)), "train_s": sum(n_f) / rate,
                     "train_strides": float(sum(n / rate / T for n, T in zip(n_f, periods, strict=True))),
                     "rmse_deg": pooled["rmse_deg"], "phase_shift_rmse_deg": pooled["phase_shift_rmse_deg"],
                     "ridge_rmse_deg": pooled["ridge_rmse_deg"], "median_rmse_deg": pooled["median_rmse_deg"],
                     "best_epoch": model.best_epoch_})
    return {"rows": rows, "n_test": pooled["n_test"], "n_recordings": len(recordings), "config": config.to_dict()}


# ------------------------------------------------------------------------------------ evaluation
def evaluate_split(x: np.ndarray, y: np.ndarray, rate: float, config: EchoConfig, split: Split,
                   model: EchoMLP | None = None, ridge: RidgeWindows | None = None,
                   progress: Any = None) -> dict[str, Any]:
    """Train (unless ``model`` and ``ridge`` are given) on the first part; score ANN and baselines on the rest.

    Parameters
    ----------
    x, y
        ``(n,)`` input-side and contralateral ankle-foot angles, rad, at ``rate`` Hz.
    config
        Estimator settings (window, horizon, ...).
    split
        Chronological split; no window crosses ``split.n_train``.  ``n_train == 0`` (a recording the
        model was not trained on) scores every window with the given ``model`` and ``ridge``.
    progress
        Passed to :meth:`EchoMLP.fit`.

    Notes
    -----
    All three estimators are scored on the same windows: the test windows whose half-stride shifted
    sample ``t + h − T/2`` lies in the recording.  T is the stride period of the input side
    (:func:`stride_period`) over the training part, or over the whole recording when ``n_train == 0``.

    Returns
    -------
    dict
        ``model``, ``ridge``, ``t_test`` (indices), ``y_test``/``pred``/``phase``/``ridge_pred`` (rad),
        ``rmse_deg``, ``rmse_pct_range`` (% of the test target range), ``range_deg``,
        ``phase_shift_rmse_deg``, ``ridge_rmse_deg``, ``period_s``, ``n_train``, ``n_test`` (windows).
    """
    w, h = config.window, config.horizon
    if split.n_train > 0:
        if model is None:
            model, Xtr, ytr = fit_model(x, y, config, split.n_train, progress)
        else:
            Xtr, ytr, _, _ = training_set(x, y, model.config, split.n_train)
        if ridge is None:
            ridge = RidgeWindows(gap=w - 1 + h, validation_fraction=config.validation_fraction).fit(Xtr, ytr)
        period = stride_period(x[:split.n_train], rate)
        n_train = int(Xtr.shape[0])
    else:
        if model is None or ridge is None:
            raise ValueError("n_train == 0 needs a trained model and ridge baseline")
        period = stride_period(x, rate)
        n_train = 0
    Xte, yte, tte = make_windows(x, y, w, h, split.n_train, split.n)
    ok = tte + h - 0.5 * period * rate >= 0
    Xte, yte, tte = Xte[ok], yte[ok], tte[ok]
    if yte.size < 2:
        raise ValueError(f"only {yte.size} test windows; expected a longer recording")
    pred = model.predict(Xte)
    phase = phase_shift_predict(x, tte, period, rate, h)
    ridge_pred = ridge.predict(Xte)
    rng_deg = float(np.degrees(np.ptp(yte)))
    err_deg = float(np.degrees(rmse(pred, yte)))
    return {
        "model": model, "ridge": ridge, "t_test": tte, "y_test": yte, "pred": pred, "phase": phase,
        "ridge_pred": ridge_pred, "rmse_deg": err_deg,
        "rmse_pct_range": 100 * err_deg / rng_deg if rng_deg > 0 else float("nan"),
        "range_deg": rng_deg, "period_s": period,
        "phase_shift_rmse_deg": float(np.degrees(rmse(phase, yte))),
        "ridge_rmse_deg": float(np.degrees(rmse(ridge_pred, yte))),
        "n_train": n_train, "n_test": int(yte.size),
    }


def score_recipe(x: np.ndarray, y: np.ndarray, rate: float, config: EchoConfig, n_train: int, n_stop: int,
                 seeds: tuple[int, ...] = (0, 1, 2)) -> dict[str, Any]:
    """Train on samples ``[0, n_train)`` with ``config`` (one model per seed) and score ``[n_train, n_stop)``.

    The building block of validation-based choices: with ``n_stop`` = the end of the training part
    and ``n_train`` a fraction of it, nothing of the held-back test part is touched.

    Parameters
    ----------
    x, y
        ``(n,)`` input-side and contralateral angles, rad, at ``rate`` Hz.

    Returns
    -------
    dict
        ``ann_deg`` (mean over seeds), ``ann_sd_deg``, ``ann_each_deg``, ``phase_shift_deg``,
        ``ridge_deg`` (RMSE, degrees, on the same windows), ``best_epochs``, ``n_windows``.
    """
    from dataclasses import replace

    w, h = config.window, config.horizon
    Xv, yv, tv = make_windows(x, y, w, h, n_train, n_stop)
    period = stride_period(x[:n_train], rate)
    ok = tv + h - 0.5 * period * rate >= 0
    Xv, yv, tv = Xv[ok], yv[ok], tv[ok]
    if yv.size < 2:
        raise ValueError(f"only {yv.size} scoring windows in samples {n_train}..{n_stop}")
    each, epochs = [], []
    Xtr = ytr = None
    for seed in seeds:
        model, Xtr, ytr = fit_model(x, y, replace(config, seed=int(seed)), n_train)
        each.append(float(np.degrees(rmse(model.predict(Xv), yv))))
        epochs.append(model.best_epoch_)
    ridge = RidgeWindows(gap=w - 1 + h, validation_fraction=config.validation_fraction).fit(Xtr, ytr)
    return {"ann_deg": float(np.mean(each)), "ann_sd_deg": float(np.std(each)), "ann_each_deg": each,
            "phase_shift_deg": float(np.degrees(rmse(phase_shift_predict(x, tv, period, rate, h), yv))),
            "ridge_deg": float(np.degrees(rmse(ridge.predict(Xv), yv))), "best_epochs": epochs,
            "n_windows": int(yv.size)}


#: Window lengths (samples) of the sweep the stage records next to the paper's 40 (issue 5 follow-up).
SWEEP_WINDOWS = (20, 30, 40, 50, 60, 80, 100, 120)


def window_sweep(x: np.ndarray, y: np.ndarray, rate: float, config: EchoConfig, split: Split,
                 windows: tuple[int, ...] = SWEEP_WINDOWS, seeds: tuple[int, ...] = (0,)) -> dict[str, Any]:
    """Test RMSE of the ANN and both baselines as a function of the window length, on one split.

    Every window length is trained on samples ``[0, split.n_train)`` (``config`` with only the window
    changed) and scored on the **same** test targets: those whose longest window lies in the test
    part, ``t ≥ n_train + max(windows) − 1`` (and whose half-stride sample exists), so the rows are
    comparable.  Angles ``x``, ``y`` (n,) rad at ``rate`` Hz.

    Returns
    -------
    dict
        ``rows``: per window ``{"window", "window_s", "ann_rmse_deg", "ann_sd_deg", "ridge_rmse_deg"}``;
        ``phase_shift_rmse_deg`` (one value: it does not depend on the window), ``half_stride_samples``
        (T/2·rate), ``n_test``, ``crossover_window`` (the shortest window whose mean ANN RMSE is below
        the phase shift, or None).
    """
    from dataclasses import replace

    h = config.horizon
    wmax = max(windows)
    period = stride_period(x[:split.n_train], rate)
    t = np.arange(split.n_train + wmax - 1, split.n - h)
    t = t[t + h - 0.5 * period * rate >= 0]
    if t.size < 2:
        raise ValueError(f"only {t.size} test targets for windows up to {wmax}")
    target = np.asarray(y, dtype=float)[t + h]
    phase = float(np.degrees(rmse(phase_shift_predict(x, t, period, rate, h), target)))
    rows = []
    for w in windows:
        cfg = replace(config, window=int(w))
        Xte = np.lib.stride_tricks.sliding_window_view(np.asarray(x, dtype=float), w)[t - w + 1]
        each = []
        Xtr = ytr = None
        for seed in seeds:
            model, Xtr, ytr = fit_model(x, y, replace(cfg, seed=int(seed)), split.n_train)
            each.append(float(np.degrees(rmse(model.predict(Xte), target))))
        ridge = RidgeWindows(gap=w - 1 + h, validation_fraction=cfg.validation_fraction).fit(Xtr, ytr)
        rows.append({"window": int(w), "window_s": w / rate, "ann_rmse_deg": float(np.mean(each)),
                     "ann_sd_deg": float(np.std(each)), "ann_each_deg": each,
                     "ridge_rmse_deg": float(np.degrees(rmse(ridge.predict(Xte), target)))})
    cross = next((r["window"] for r in rows if r["ann_rmse_deg"] < phase), None)
    return {"rows": rows, "phase_shift_rmse_deg": phase, "half_stride_samples": 0.5 * period * rate,
            "period_s": period, "n_test": int(t.size), "crossover_window": cross, "seeds": list(seeds)}


# ---------------------------------------------------------------------- oracle floors (issue 14 §3)
#: Prominence of the plantarflexion minimum that marks a stride in :func:`stride_marks`, rad (8°).
STRIDE_MARK_PROMINENCE = float(np.radians(8.0))
#: Points per half (minimum → maximum, maximum → next minimum) of a time-normalised stride.
ORACLE_POINTS = 100


def stride_marks(y: np.ndarray, period_s: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Two marks per stride of an ankle-foot angle: the plantarflexion minima and the maximum between them.

    Parameters
    ----------
    y
        ``(n,)`` ankle-foot angle, rad (dorsiflexion +).
    period_s, rate
        Stride period, s, and sampling rate, Hz.

    Returns
    -------
    mins, maxs
        Sample indices of the minima (prominence ≥ :data:`STRIDE_MARK_PROMINENCE`, at least 0.6 stride
        apart; the push-off peak) and, for each pair of consecutive minima, of the largest angle between
        them (``len(mins) - 1`` entries; late-stance dorsiflexion).
    """
    from scipy.signal import find_peaks

    y = np.asarray(y, dtype=float)
    mins, _ = find_peaks(-y, distance=max(1, int(0.6 * period_s * rate)), prominence=STRIDE_MARK_PROMINENCE)
    maxs = np.array([a + int(np.argmax(y[a:b])) for a, b in zip(mins[:-1], mins[1:], strict=True)], dtype=int)
    return mins, maxs


def _normalised_stride(y: np.ndarray, a: int, m: int, b: int) -> np.ndarray:
    """Stride ``a … b`` with maximum ``m`` resampled to 2 · ORACLE_POINTS points (each half on its own)."""
    k, i = ORACLE_POINTS, np.arange(len(y))
    return np.r_[np.interp(np.linspace(a, m, k, endpoint=False), i, y),
                 np.interp(np.linspace(m, b, k, endpoint=False), i, y)]


def oracle_estimates(y: np.ndarray, t: np.ndarray, rate: float, period_s: float,
                     templates_from: list[tuple[np.ndarray, int]]) -> dict[str, np.ndarray]:
    """Estimates of ``y[t]`` that know the target's own stride timing — references, not estimators.

    Both place ``t`` in its stride by the target's own marks (:func:`stride_marks`: phase 0 at the
    minimum, 0.5 at the maximum, 1 at the next minimum, linear in between) — timing that an estimator
    working from the other ankle does not have:

    * ``previous_stride``: the same ankle one stride earlier at the same phase (stride-to-stride
      variability of the target);
    * ``template``: the pointwise median of the time-normalised strides of ``templates_from`` (strides
      whose minima both lie before ``n_i`` and whose length is within 10 % of their median), at the
      same phase (the shape variability around a typical stride).

    Parameters
    ----------
    y
        ``(n,)`` target ankle-foot angle, rad, at ``rate`` Hz.
    t
        ``(m,)`` sample indices to estimate.
    rate
        Sampling rate of ``y`` and of ``templates_from``, Hz.
    period_s
        Stride period of ``y``, s (for the marks).
    templates_from
        ``[(y_i (n_i,), n_i), ...]`` — angles (rad) whose first ``n_i`` samples give the template strides.

    Returns
    -------
    dict
        ``previous_stride``, ``template``: ``(m,)`` rad, NaN where ``t`` is not inside a marked stride (or,
        for ``previous_stride``, in the first one).
    """
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=int)
    mins, maxs = stride_marks(y, period_s, rate)
    k, phase, ok = _stride_phase(t, mins, maxs)
    template = np.full(t.shape, np.nan)
    tm = _median_stride(templates_from, period_s, rate)
    if tm is not None and ok.any():
        template[ok] = _at_phase(tm, phase[ok])
    grid = np.linspace(0.0, 1.0, 2 * ORACLE_POINTS, endpoint=False)
    previous = np.full(t.shape, np.nan)
    has_previous = ok & (k >= 1)
    for j in np.unique(k[has_previous] - 1).tolist():  # each previous stride resampled once, not per sample
        sel = has_previous & (k - 1 == j)
        previous[sel] = np.interp(phase[sel], grid, _normalised_stride(y, mins[j], maxs[j], mins[j + 1]))
    return {"previous_stride": previous, "template": template}


def _stride_phase(t: np.ndarray, mins: np.ndarray, maxs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stride index ``k``, phase (0 at ``mins[k]``, 0.5 at ``maxs[k]``, 1 at ``mins[k+1]``) and validity of ``t``."""
    k = np.searchsorted(mins, t, side="right") - 1
    ok = (k >= 0) & (k + 1 < len(mins))
    kk = np.where(ok, k, 0)
    a, mid, b = (mins[kk], maxs[kk], mins[kk + 1]) if len(maxs) else (kk, kk, kk + 1)
    phase = np.where(t < mid, 0.5 * (t - a) / np.maximum(mid - a, 1), 0.5 + 0.5 * (t - mid) / np.maximum(b - mid, 1))
    return k, phase, ok


def _median_stride(templates_from: list[tuple[np.ndarray, int]], period_s: float, rate: float) -> np.ndarray | None:
    """Pointwise median of the typical (length within 10 % of the median) time-normalised strides."""
    strides = []
    for ys, n in templates_from:
        m1, m2 = stride_marks(np.asarray(ys, dtype=float)[:n], period_s, rate)
        if len(m1) < 2:
            continue
        lengths = np.diff(m1)
        typical = np.abs(lengths - np.median(lengths)) < 0.1 * np.median(lengths)
        strides += [_normalised_stride(np.asarray(ys, dtype=float), m1[j], m2[j], m1[j + 1])
                    for j in np.flatnonzero(typical)]
    return np.median(np.array(strides), axis=0) if strides else None


def _at_phase(template: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """A time-normalised stride (2 · ORACLE_POINTS points) at phases in [0, 1], periodic."""
    grid = np.linspace(0.0, 1.0, 2 * ORACLE_POINTS, endpoint=False)
    return np.interp(phase, np.r_[grid, 1.0], np.r_[template, template[0]])


def other_side_template(x: np.ndarray, y: np.ndarray, t: np.ndarray, rate: float, period_s: float,
                        n_train: int) -> np.ndarray:
    """The median training stride of ``y`` placed by the marks of the *other* ankle ``x`` — timing from ``x`` only.

    The target's marks are predicted as the input's marks (:func:`stride_marks` of ``x``) plus the median
    delay, over the training part, from each training mark of ``y`` back to the latest mark of the same kind
    of ``x`` (between 0 and one stride).  Set beside :func:`oracle_estimates`' ``template`` (the target's own
    marks), it measures what the inter-limb timing — the part the other ankle does not fix — costs.
    Not causal (a predicted mark can lie up to a stride delay after ``t``): a reference, not an estimator.

    Parameters
    ----------
    x, y
        ``(n,)`` input-side and target ankle-foot angles, rad, at ``rate`` Hz.
    t
        ``(m,)`` sample indices to estimate.
    rate
        Sampling rate, Hz.
    period_s
        Stride period, s (for the marks).
    n_train
        Samples ``[0, n_train)`` give the delays and the template strides.

    Returns
    -------
    ``(m,)`` rad, NaN where ``t`` is not inside a predicted stride.
    """
    x, y, t = np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(t, dtype=int)
    x_min, x_max = stride_marks(x, period_s, rate)
    y_min, y_max = stride_marks(y[:n_train], period_s, rate)

    def delay(target: np.ndarray, source: np.ndarray) -> float:
        j = np.searchsorted(source, target, side="right") - 1
        d = target[j >= 0] - source[j[j >= 0]]
        d = d[(d > 0) & (d < period_s * rate)]
        return float(np.median(d)) if d.size else float("nan")

    out = np.full(t.shape, np.nan)
    d_min, d_max = delay(y_min, x_min), delay(y_max, x_max)
    tm = _median_stride([(y, n_train)], period_s, rate)
    if tm is None or not np.isfinite(d_min + d_max) or len(x_min) < 2:
        return out
    p_min, p_max = x_min + d_min, x_max + d_max
    # one predicted maximum per predicted stride: the first inside it, else the stride's middle
    mids = []
    for a, b in zip(p_min[:-1], p_min[1:], strict=True):
        inside = p_max[(p_max > a) & (p_max < b)]
        mids.append(inside[0] if inside.size else 0.5 * (a + b))
    k, phase, ok = _stride_phase(t.astype(float), p_min, np.array(mids))
    out[ok] = _at_phase(tm, phase[ok])
    return out


# ---------------------------------------------------------------------------- streaming controller
def stiffness_command(angle: np.ndarray | float, gain: float, offset: float,
                      k_min: float | None = None, k_max: float | None = None) -> np.ndarray | float:
    """Target stiffness linear in the estimated ankle-foot angle (AVSPA §III.C.2.2).

    ``K = gain · angle + offset``, clipped to ``[k_min, k_max]`` when given.  ``angle`` rad,
    ``gain`` N·m/rad per rad, ``offset`` and the result N·m/rad.
    """
    k = gain * np.asarray(angle, dtype=float) + offset
    if k_min is not None or k_max is not None:
        k = np.clip(k, k_min, k_max)
    return float(k) if np.ndim(k) == 0 else k


class EchoController:
    """Streaming estimator: one input-side sample in, one contralateral estimate out.

    A preallocated ring buffer of ``2·window`` standardised samples is written twice per step (at
    ``i`` and ``i + window``), so the last ``window`` samples are always one contiguous view and a
    step allocates nothing but the returned float.  Until ``window`` samples have arrived the buffer
    is padded with the first sample (``ready`` is False meanwhile).

    An ensemble (``k`` members) is evaluated as one stacked network: the first layers' weights side by
    side (one ``window × k·units`` product), the hidden-to-hidden layers as one batched product of
    ``k`` blocks, and the output layers as one dot product over all ``k·units`` activations (their
    sum, divided by ``k``), so a step makes one product per layer whatever ``k`` (measured in
    ``bench/bench_echo.py``).

    Parameters
    ----------
    model
        A trained :class:`EchoMLP`.
    gain, offset
        Stiffness command (see :func:`stiffness_command`), N·m/rad per rad and N·m/rad.
    """

    def __init__(self, model: EchoMLP, gain: float = 0.0, offset: float = 0.0):
        cfg = model.config
        self.window = cfg.window
        self.gain, self.offset = float(gain), float(offset)
        self._x_mean, self._x_inv = model.x_mean_, 1.0 / model.x_std_
        self._y_mean, self._y_std = model.y_mean_, model.y_std_
        members = getattr(model, "members_", None) or [model.params_]
        self._members = [([np.ascontiguousarray(p) for p in m[0::2]], [np.ascontiguousarray(p) for p in m[1::2]])
                         for m in members]
        self._W, self._b = self._members[0]
        self._h = [np.empty(w.shape[1]) for w in self._W[:-1]]
        self._out = np.empty(1)
        self._k = k = len(self._members)
        if k > 1:  # stacked ensemble (see the class docstring)
            Ws = [[m[0][j] for m in self._members] for j in range(len(self._W))]
            bs = [[m[1][j] for m in self._members] for j in range(len(self._W))]
            self._W0 = np.ascontiguousarray(np.concatenate(Ws[0], axis=1))  # (window, k·h0)
            self._b0 = np.concatenate(bs[0])
            self._Wm = [np.ascontiguousarray(np.stack(w)) for w in Ws[1:-1]]  # (k, h_j, h_j+1)
            self._bm = [np.stack(b)[:, None, :] for b in bs[1:-1]]  # (k, 1, h_j+1)
            self._hm = [np.empty((k, 1, w.shape[2])) for w in self._Wm]
            self._h0 = np.empty(self._W0.shape[1])
            self._Wout = np.ascontiguousarray(np.concatenate([w[:, 0] for w in Ws[-1]]))  # (k·h_last,)
            self._bout = float(np.mean([b[0] for b in bs[-1]]))
        self._buf = np.zeros(2 * self.window)
        self.reset()

    def reset(self) -> None:
        """Forget the history."""
        self._i = 0
        self._n = 0

    @property
    def ready(self) -> bool:
        """True once a full window of real samples has been seen."""
        return self._n >= self.window

    def step(self, sample: float) -> float:
        """Push one input-side angle (rad); return the contralateral estimate (rad)."""
        s = (sample - self._x_mean) * self._x_inv
        w, buf = self.window, self._buf
        if self._n == 0:
            buf[:] = s
        i = self._i
        buf[i] = s
        buf[i + w] = s
        self._i = i + 1 if i + 1 < w else 0
        self._n += 1
        x = buf[self._i:self._i + w]  # oldest ... newest
        if self._k > 1:
            return self._stacked(x) * self._y_std + self._y_mean
        h = x  # one network: self._W / self._b are its layers
        for W, b, out in zip(self._W[:-1], self._b[:-1], self._h, strict=True):
            np.dot(h, W, out=out)
            out += b
            np.maximum(out, 0.0, out=out)
            h = out
        np.dot(h, self._W[-1], out=self._out)
        return (self._out[0] + self._b[-1][0]) * self._y_std + self._y_mean

    def _stacked(self, x: np.ndarray) -> float:
        """Mean standardised output of the ensemble members for the standardised window ``x``."""
        h = self._h0
        np.dot(x, self._W0, out=h)
        h += self._b0
        np.maximum(h, 0.0, out=h)
        hk = h.reshape(self._k, 1, -1)
        for W, b, out in zip(self._Wm, self._bm, self._hm, strict=True):
            np.matmul(hk, W, out=out)
            out += b
            np.maximum(out, 0.0, out=out)
            hk = out
        return float(np.dot(hk.reshape(-1), self._Wout)) / self._k + self._bout

    def stiffness(self, estimate: float) -> float:
        """Stiffness command (N·m/rad) for an estimate (rad)."""
        return self.gain * estimate + self.offset


# ================================================================== checks (stage)
#: Fewer training windows than this (about 60 s at 80 Hz) gets a warning: few strides to learn from.
FEW_TRAINING_WINDOWS = 5000


def result_warnings(res: dict[str, Any]) -> list[str]:
    """Warnings for an evaluation: small training set, ANN not better than a baseline.

    Parameters
    ----------
    res
        An evaluation (``n_train``, ``model``, ``period_s``, ``rmse_deg`` and both baselines' RMSE).
    """
    out = []
    if 0 < res["n_train"] < FEW_TRAINING_WINDOWS:
        period = res.get("period_s") or float("nan")
        secs = res["n_train"] / res["model"].config.rate
        out.append(f"only {res['n_train']} training windows ({secs:.1f} s, at most {secs / period:.0f} strides): "
                   "the estimator sees few strides")
    for name, key in (("half-stride phase shift", "phase_shift_rmse_deg"), ("ridge regression", "ridge_rmse_deg")):
        if res["rmse_deg"] >= res[key]:
            out.append(f"ANN RMSE {res['rmse_deg']:.2f} deg does not beat the {name} baseline "
                       f"({res[key]:.2f} deg): worse by {res['rmse_deg'] - res[key]:.2f} deg")
    return out


def checks(res: dict[str, Any]) -> list[dict[str, Any]]:
    """Published numbers (AVSPA §IV.E) next to gaitlab's, and the must-beat-the-baselines checks.

    Parameters
    ----------
    res
        An evaluation (``rmse_deg``, ``rmse_pct_range``).
    """
    src = "AVSPA (Sun, He, Vujaklija) §IV.E"
    return [
        {"name": "echo ANN RMSE", "measured": res["rmse_deg"], "published": RMSE_DEG_AVSPA, "unit": "deg",
         "tolerance": RMSE_DEG_AVSPA, "pass": abs(res["rmse_deg"] - RMSE_DEG_AVSPA) <= RMSE_DEG_AVSPA,
         "source": src + " (different subject and recording: agreement is not expected to be close)"},
        {"name": "echo ANN RMSE % of angle range", "measured": res["rmse_pct_range"],
         "published": RMSE_PCT_RANGE_AVSPA, "unit": "%", "tolerance": RMSE_PCT_RANGE_AVSPA,
         "pass": abs(res["rmse_pct_range"] - RMSE_PCT_RANGE_AVSPA) <= RMSE_PCT_RANGE_AVSPA, "source": src},
    ]


def baseline_checks(res: dict[str, Any]) -> list[dict[str, Any]]:
    """The ANN against both baselines on the same test windows (issue 5 §3: it must beat both).

    Parameters
    ----------
    res
        An evaluation (``rmse_deg``, ``phase_shift_rmse_deg``, ``ridge_rmse_deg``).
    """
    return [{"name": f"ANN beats {name}", "ann_rmse_deg": res["rmse_deg"], "baseline_rmse_deg": res[key],
             "margin_deg": res[key] - res["rmse_deg"], "pass": res["rmse_deg"] < res[key]}
            for name, key in (("half-stride phase shift", "phase_shift_rmse_deg"),
                              ("ridge regression", "ridge_rmse_deg"))]


def sweep_warnings(sweep: dict[str, Any], window: int) -> list[str]:
    """The window-length sweep in words: where (if anywhere) the ANN overtakes the phase shift.

    Parameters
    ----------
    sweep
        :func:`window_sweep` result (empty: no sweep, no warning).
    window
        The model's own window, samples.
    """
    if not sweep:
        return []
    cross, half = sweep["crossover_window"], sweep["half_stride_samples"]
    ph = sweep["phase_shift_rmse_deg"]
    if cross is None:
        return [f"window sweep {[r['window'] for r in sweep['rows']]}: the ANN does not beat the half-stride phase "
                f"shift ({ph:.2f} deg) at any window length on this split (half a stride = {half:.0f} samples)"]
    if cross > window:
        return [f"window sweep: the ANN beats the half-stride phase shift ({ph:.2f} deg) only from a window of "
                f"{cross} samples on (half a stride = {half:.0f} samples; this model: {window})"]
    return []
