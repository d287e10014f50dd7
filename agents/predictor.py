"""Training the learned grasp-success model (torch) on a ``sawyer-grasp dataset`` folder.

The labels are simulated outcomes of every offered candidate from the same seeded state
(:mod:`scaleout.jobs`), better labels than any analytic score: Dex-Net (Mahler et al., RSS
2017) learned grasp quality from analytic labels; here the simulator judges each candidate.

Training holds out a seeded fifth of the objects (never a random fifth of rows: rows of one
object are alike) for early stopping and for the calibration temperature (Guo et al., ICML
2017), and records the held-out Brier score and AUC in the model file. The fitted network is
exported to numpy (:class:`analytic_planner.learned.SuccessModel`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from analytic_planner.learned import (
    GEOMETRY_MODEL_FEATURES,
    MODEL_FEATURES,
    SuccessModel,
    model_inputs,
)
from analytic_planner.stats import roc_auc
from sawyer_grasp_common.errors import InputError


class GraspTable(NamedTuple):
    """A dataset's rows as arrays.

    Attributes
    ----------
    X : (n, f) float
        Model inputs, laid out as ``names``.
    y : (n,) bool
        Simulated success.
    objects : (n,) str
        The object's mesh hash.
    scenes : (n,) int
        Scene id: rows of one scene share it (the candidates offered together).
    slots : (n,) int
        Rank of the candidate among its scene's offered ones (0: the env's top-1).
    scores : dict of str to (n,) float
        The analytic scores: gravity_resistance (N), ferrari_canny, robust_force_closure.
    empty_scenes : int
        Scenes of the dataset where no candidate was offered (no rows): a failure for every
        policy, as in the env (choosing an empty slot fails).
    names : tuple of str
        The columns of ``X``: :data:`analytic_planner.learned.MODEL_FEATURES`, or
        :data:`~analytic_planner.learned.GEOMETRY_MODEL_FEATURES` with what the pads meet.
    """

    X: np.ndarray
    y: np.ndarray
    objects: np.ndarray
    scenes: np.ndarray
    slots: np.ndarray
    scores: dict[str, np.ndarray]
    empty_scenes: int = 0
    names: tuple[str, ...] = MODEL_FEATURES

    def take(self, rows: np.ndarray) -> GraspTable:
        """The table of ``rows`` (a boolean mask or indices; no scene left empty counted)."""
        scores = {k: v[rows] for k, v in self.scores.items()}
        return GraspTable(
            self.X[rows],
            self.y[rows],
            self.objects[rows],
            self.scenes[rows],
            self.slots[rows],
            scores,
            0,
            self.names,
        )


def read_grasps(folders: list[Path], geometry: bool = False) -> GraspTable:
    """The rows of one or more dataset folders (scene ids kept distinct across folders); with
    ``geometry``, each row's inputs end with what the pads meet (:func:`row_geometry`)."""
    from scaleout.shards import read_dataset

    parts = []
    for k, folder in enumerate(folders):
        t = read_dataset(folder)
        if t.num_rows == 0:
            raise InputError(f"{folder}: the dataset has no rows")
        trial = np.asarray(t["trial"].to_numpy(), dtype=np.int64)
        obj = np.asarray(t["object_index"].to_numpy(), dtype=np.int64)
        scene = (k << 40) | (obj << 20) | trial
        X = model_inputs(
            np.asarray(t["features"].to_pylist(), dtype=float),
            np.asarray(t["extents"].to_pylist(), dtype=float),
            row_geometry(folder, t) if geometry else None,
        )
        names = ("gravity_resistance", "ferrari_canny", "robust_force_closure")
        scores = {n: np.asarray(t[n].to_numpy(), dtype=float) for n in names}
        objects = np.array(t["mesh_hash"].to_pylist())  # one object, whichever folder
        slots = np.asarray(t["slot"].to_numpy(), dtype=np.int64)
        empty = _empty_scenes(folder, obj, trial)
        y = t["success"].to_numpy()
        layout = GEOMETRY_MODEL_FEATURES if geometry else MODEL_FEATURES
        part = GraspTable(X, y, objects, scene, slots, scores, empty, layout)
        if geometry:  # the rows of a changed mesh have no geometry
            part = part.take(np.isfinite(X).all(axis=1))._replace(empty_scenes=empty)
        parts.append(part)
    return GraspTable(
        np.concatenate([p.X for p in parts]),
        np.concatenate([p.y for p in parts]).astype(bool),
        np.concatenate([p.objects for p in parts]),
        np.concatenate([p.scenes for p in parts]),
        np.concatenate([p.slots for p in parts]),
        {n: np.concatenate([p.scores[n] for p in parts]) for n in parts[0].scores},
        sum(p.empty_scenes for p in parts),
        parts[0].names,
    )


def row_geometry(folder: Path, table: Any) -> np.ndarray:
    """(n, 15) float: what the pads meet (``GEOMETRY_NAMES``) for each row of a dataset (row
    version 2), under the object pose the row's grasp was aimed with
    (``T_world_tip @ inv(T_obj_tip)``).

    The rows of an object whose mesh file now loads as another mesh than the rows name (its
    ``mesh_hash``) get NaN, with one warning: their candidates are not on this mesh; so do rows
    whose ``T_obj_tip`` is NaN (not known to :func:`scaleout.upgrade.add_tip_poses`).

    Raises
    ------
    InputError
        The rows do not carry ``T_obj_tip`` (row version 1).
    """
    import json
    import warnings

    from analytic_planner.pad_geometry import GEOMETRY_NAMES, pad_geometry
    from sawyer_grasp_env.candidates import load_object_mesh, object_files
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.sim.collision_shape import mesh_digest

    if "T_obj_tip" not in table.schema.names:
        raise InputError(
            f"{folder}: the rows do not carry T_obj_tip (row version 1): make the dataset "
            "again, or upgrade it with scaleout.upgrade.add_tip_poses"
        )
    files = object_files(json.loads((Path(folder) / "manifest.json").read_text())["objects"])
    n = table.num_rows
    objects = np.asarray(table["object_index"].to_numpy(), dtype=np.int64)
    hashes = np.array(table["mesh_hash"].to_pylist())
    T_obj_tip = np.asarray(table["T_obj_tip"].to_pylist(), dtype=float).reshape(n, 4, 4)
    T_world_tip = np.asarray(table["T_world_tip"].to_pylist(), dtype=float).reshape(n, 4, 4)
    R_believed = (T_world_tip @ np.linalg.inv(T_obj_tip))[:, :3, :3]
    gripper = EnvConfig().sim.gripper
    out, changed = np.full((n, len(GEOMETRY_NAMES)), np.nan), []
    for o in np.unique(objects):
        rows = np.flatnonzero(objects == o)
        mesh = load_object_mesh(files[o])
        if mesh_digest(mesh) != hashes[rows[0]]:
            changed.append(files[o].name)
            continue
        rows = rows[np.isfinite(T_obj_tip[rows]).all(axis=(1, 2))]  # NaN: pose not known
        out[rows] = pad_geometry(mesh, T_obj_tip[rows], R_believed[rows], gripper)
    if changed:
        warnings.warn(
            f"{folder}: {len(changed)} object(s) load as another mesh than their rows were made "
            f"with ({', '.join(changed[:5])}); their rows are left out of the geometry model",
            RuntimeWarning,
            stacklevel=3,
        )
    return out


def _empty_scenes(folder: Path, objects: np.ndarray, trials: np.ndarray) -> int:
    """Scenes of a dataset without rows: of its ``--episodes``, those absent; of its
    ``--trials`` per object, those absent for objects that have rows (an object with none is
    one the env never draws)."""
    import json

    from scaleout.jobs import EPISODES_PER_SHARD

    manifest = json.loads((Path(folder) / "manifest.json").read_text())
    if "episodes" in manifest:  # the episodes of the shards written so far
        n = int(manifest["episodes"])
        shards = [int(f.stem.split("-")[1]) for f in Path(folder).glob("shard-*.parquet")]
        expected = sum(min(EPISODES_PER_SHARD, n - k * EPISODES_PER_SHARD) for k in shards)
        return expected - len(np.unique(trials))
    per_object = int(manifest.get("trials", 0))
    return sum(per_object - len(np.unique(trials[objects == o])) for o in np.unique(objects))


@dataclass(frozen=True)
class FitConfig:
    """How the success model is trained.

    Attributes
    ----------
    hidden : tuple of int
        Hidden layer widths.
    epochs : int
        Full-batch Adam steps at most (the best held-out loss is kept).
    lr, weight_decay : float
    holdout : float
        Fraction of objects held out for early stopping and calibration.
    seed : int
    """

    hidden: tuple[int, ...] = (64, 64)
    epochs: int = 1500
    lr: float = 3e-3
    weight_decay: float = 1e-4
    holdout: float = 0.2
    seed: int = 0


def split_objects(objects: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """(n,) bool: rows of a seeded ``fraction`` of the distinct objects (at least one)."""
    names = np.unique(objects)
    rng = np.random.default_rng(seed)
    held = rng.permutation(names)[: max(1, round(fraction * len(names)))]
    return np.isin(objects, held)


def fit_model(data: GraspTable, config: FitConfig, record: dict[str, Any]) -> SuccessModel:
    """Train, keep the epoch of lowest held-out loss, calibrate, export to numpy.

    Raises
    ------
    InputError
        Fewer than two objects, labels of only one kind, or held-out (or training) objects
        whose rows are all of one kind (nothing to validate on); torch missing.
    """
    try:
        import torch
    except ImportError:
        raise InputError(
            "training the success model needs torch: pip install 'sawyer-grasp[rl]' (install "
            "torch's CPU build first); using a trained model needs only numpy"
        ) from None

    if len(np.unique(data.objects)) < 2 or data.y.all() or not data.y.any():
        raise InputError("training needs rows of two or more objects, successes and failures")
    held = split_objects(data.objects, config.holdout, config.seed)
    for part, rows in (("held-out", held), ("training", ~held)):
        labels = data.y[rows]
        if labels.all() or not labels.any():
            raise InputError(
                f"the {part} objects' {int(rows.sum())} rows are all "
                f"{'successes' if labels.all() else 'failures'}: the model could not be "
                f"validated (Brier and AUC need both); give more objects than the "
                f"{len(np.unique(data.objects))} here"
            )
    torch.manual_seed(config.seed)
    torch.set_num_threads(1)  # the same floating-point sums on any machine
    mean, std = data.X[~held].mean(axis=0), data.X[~held].std(axis=0)
    std = np.where(std > 1e-8, std, 1.0)
    x = torch.tensor((data.X - mean) / std, dtype=torch.float32)
    y = torch.tensor(data.y, dtype=torch.float32)
    net = _network(len(data.names), config.hidden)
    best = _train(net, x, y, torch.tensor(held), config)
    net.load_state_dict(best)
    with torch.no_grad():
        logits = net(x).squeeze(1).numpy().astype(np.float64)
    temperature = fit_temperature(logits[held], data.y[held])
    layers = [m for m in net if isinstance(m, torch.nn.Linear)]
    model = SuccessModel(
        [m.weight.detach().numpy().T.astype(np.float64) for m in layers],
        [m.bias.detach().numpy().astype(np.float64) for m in layers],
        mean,
        std,
        temperature,
        feature_names=data.names,
    )
    p = model.predict(data.X[held])
    facts = {
        "fit": asdict(config),
        "rows": len(data.y),
        "objects": len(np.unique(data.objects)),
        "heldout_rows": int(held.sum()),
        "heldout_brier": brier(p, data.y[held]),
        "heldout_auc": roc_auc(p, data.y[held]),
        "success_rate": float(data.y.mean()),
    }
    return replace(model, record={**record, **facts})


def _network(inputs: int, hidden: tuple[int, ...]) -> Any:
    import torch

    layers: list[Any] = []
    width = inputs
    for h in hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.ReLU()]
        width = h
    layers.append(torch.nn.Linear(width, 1))
    return torch.nn.Sequential(*layers)


def _train(net: Any, x: Any, y: Any, held: Any, cfg: FitConfig) -> dict[str, Any]:
    import torch

    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    best_loss, best = float("inf"), {k: v.clone() for k, v in net.state_dict().items()}
    for _ in range(cfg.epochs):
        opt.zero_grad()
        out = net(x).squeeze(1)
        loss = loss_fn(out[~held], y[~held])
        loss.backward()
        opt.step()
        with torch.no_grad():
            val = float(loss_fn(net(x[held]).squeeze(1), y[held]))
        if val < best_loss:
            best_loss, best = val, {k: v.clone() for k, v in net.state_dict().items()}
    return best


def fit_temperature(logits: np.ndarray, labels: np.ndarray) -> float:
    """The temperature T minimizing the log loss of sigmoid(logits / T) (in [0.05, 20]).

    >>> z = np.array([4.0, -4.0, 4.0, -4.0]); round(fit_temperature(z, np.array([1, 0, 0, 1])), 1)
    20.0
    """
    from scipy.optimize import minimize_scalar

    y = np.asarray(labels, dtype=float)

    def loss(log_t: float) -> float:
        z = logits / np.exp(log_t)
        return float(np.mean(np.logaddexp(0.0, z) - y * z))

    res = minimize_scalar(loss, bounds=(np.log(0.05), np.log(20.0)), method="bounded")
    return float(np.exp(res.x))


def brier(p: np.ndarray, labels: np.ndarray) -> float:
    """Mean squared error of probabilities against 0/1 outcomes.

    >>> brier(np.array([1.0, 0.0, 0.5]), np.array([1, 0, 1]))
    0.08333333333333333
    """
    return float(np.mean((np.asarray(p, dtype=float) - np.asarray(labels, dtype=float)) ** 2))


def reliability(p: np.ndarray, labels: np.ndarray, bins: int = 10) -> list[dict[str, float]]:
    """Per probability bin: mean predicted, observed success rate, count (empty bins left out)."""
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(p, edges) - 1, 0, bins - 1)
    out = []
    for b in range(bins):
        mine = which == b
        if mine.any():
            out.append(
                {
                    "predicted": float(p[mine].mean()),
                    "observed": float(np.mean(labels[mine])),
                    "count": int(mine.sum()),
                }
            )
    return out
