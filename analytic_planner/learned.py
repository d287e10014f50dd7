"""A learned grasp-success model: P(success) per candidate from its features, in pure numpy.

The model is a small multilayer perceptron trained elsewhere (:mod:`agents.predictor`, with
torch) on simulated outcomes; this module only evaluates it, so ``sawyer-grasp plan --metric
learned`` needs neither torch nor the simulator. A model file (``.npz``, no pickles) holds the
layer weights, the input standardization, a calibration temperature and a JSON record with the
feature layout (:data:`MODEL_FEATURES`, or :data:`GEOMETRY_MODEL_FEATURES` with what the pads
meet, :mod:`analytic_planner.pad_geometry`; versioned): a model is refused on features of another
layout.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analytic_planner.features import FEATURE_NAMES
from analytic_planner.pad_geometry import GEOMETRY_NAMES
from sawyer_grasp_common.errors import InputError

#: The model's inputs: a candidate's features, then the object's extents (decimetres).
MODEL_FEATURES: tuple[str, ...] = (*FEATURE_NAMES, "extent_x", "extent_y", "extent_z")
#: The inputs of a model with geometry: those, then :data:`GEOMETRY_NAMES`.
GEOMETRY_MODEL_FEATURES: tuple[str, ...] = (*MODEL_FEATURES, *GEOMETRY_NAMES)
#: The layouts a model may have.
LAYOUTS: tuple[tuple[str, ...], ...] = (MODEL_FEATURES, GEOMETRY_MODEL_FEATURES)
#: Bump when a feature's meaning changes, so old models are refused.
FEATURES_VERSION = 1
#: The shipped model (trained by the command in its JSON record, ``training.command``).
SHIPPED_MODEL = Path(__file__).resolve().parent / "data" / "success_model.npz"


@dataclass(frozen=True)
class SuccessModel:
    """An MLP with ReLU hidden layers and a sigmoid output.

    Attributes
    ----------
    weights : list of (n_in, n_out) float arrays
    biases : list of (n_out,) float arrays
    mean, std : (f,) float
        Input standardization: ``x' = (x - mean) / std``.
    temperature : float
        Calibration: P = sigmoid(logit / temperature), fitted on held-out data.
    feature_names : tuple of str
    features_version : int
    record : dict
        Training facts (data, seed, command, held-out Brier score and AUC).
    """

    weights: list[np.ndarray]
    biases: list[np.ndarray]
    mean: np.ndarray
    std: np.ndarray
    temperature: float = 1.0
    feature_names: tuple[str, ...] = MODEL_FEATURES
    features_version: int = FEATURES_VERSION
    record: dict[str, Any] = field(default_factory=dict)

    @property
    def uses_geometry(self) -> bool:
        """Whether the inputs end with the geometry features (:data:`GEOMETRY_NAMES`)."""
        return self.feature_names == GEOMETRY_MODEL_FEATURES

    def logits(self, features: np.ndarray) -> np.ndarray:
        """(n,) float: the uncalibrated log-odds of (n, f) features."""
        x = np.asarray(features, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != len(self.feature_names):
            raise InputError(
                f"the success model takes (n, {len(self.feature_names)}) features "
                f"({', '.join(self.feature_names[:3])}, ...), got shape {x.shape}"
            )
        h = (x - self.mean) / self.std
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w + b
            if k < len(self.weights) - 1:
                h = np.maximum(h, 0.0)
        return np.asarray(h[:, 0])

    def predict(self, features: np.ndarray) -> np.ndarray:
        """(n,) float in (0, 1): calibrated P(success) of (n, f) features."""
        z = self.logits(features) / self.temperature
        return np.asarray(1.0 / (1.0 + np.exp(-z)))


def model_inputs(
    features: np.ndarray, extents: np.ndarray, geometry: np.ndarray | None = None
) -> np.ndarray:
    """(n, 20) float: candidate features (n, 17) beside the object's extents (3,) or (n, 3), m;
    (n, 35) with the geometry features (n, 15) of :func:`analytic_planner.pad_geometry.pad_geometry`
    after them.

    >>> model_inputs(np.zeros((2, 17)), np.array([0.1, 0.05, 0.02]))[:, 17:].tolist()
    [[1.0, 0.5, 0.2], [1.0, 0.5, 0.2]]
    """
    f = np.asarray(features, dtype=np.float64)
    e = np.broadcast_to(np.asarray(extents, dtype=np.float64) * 10.0, (len(f), 3))
    parts = [f, e] if geometry is None else [f, e, np.asarray(geometry, dtype=np.float64)]
    return np.concatenate(parts, axis=1)


def save_model(model: SuccessModel, path: Path) -> None:
    """Write ``model`` to ``path`` (.npz) atomically."""
    meta = {
        "feature_names": list(model.feature_names),
        "features_version": model.features_version,
        "temperature": model.temperature,
        "layers": len(model.weights),
        "record": model.record,
    }
    arrays = {"mean": model.mean, "std": model.std, "meta": np.array(json.dumps(meta))}
    for k, (w, b) in enumerate(zip(model.weights, model.biases, strict=True)):
        arrays[f"w{k}"], arrays[f"b{k}"] = w, b
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent or ".", prefix=".model-", suffix=".npz")
    os.close(fd)
    try:
        np.savez(tmp, **arrays)  # type: ignore[arg-type]
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_model(path: Path | str) -> SuccessModel:
    """Read a model file; ``"shipped"`` is :data:`SHIPPED_MODEL`.

    Raises
    ------
    InputError
        Not a model file, or a model of another feature layout or version.
    """
    import zipfile

    path = SHIPPED_MODEL if str(path) == "shipped" else Path(path)
    if path.is_file() and not zipfile.is_zipfile(path):
        raise InputError(
            f"{path}: not a success-model file (expected the .npz written by 'sawyer-grasp "
            "predictor', got another kind of file)"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            layers = int(meta["layers"])
            weights = [np.asarray(data[f"w{k}"], dtype=np.float64) for k in range(layers)]
            biases = [np.asarray(data[f"b{k}"], dtype=np.float64) for k in range(layers)]
            mean, std = np.asarray(data["mean"]), np.asarray(data["std"])
    except FileNotFoundError:
        raise InputError(f"{path}: no such model file") from None
    except (OSError, KeyError, ValueError) as err:
        raise InputError(f"{path}: not a success-model file ({err})") from None
    names, version = tuple(meta["feature_names"]), int(meta["features_version"])
    if names not in LAYOUTS or version != FEATURES_VERSION:
        raise InputError(
            f"{path}: the model was trained on features v{version} ({len(names)}: "
            f"{', '.join(names[:4])}, ...), this version computes v{FEATURES_VERSION} "
            f"({' or '.join(str(len(n)) for n in LAYOUTS)}): retrain it on a new dataset"
        )
    return SuccessModel(
        weights, biases, mean, std, float(meta["temperature"]), names, version, meta["record"]
    )
