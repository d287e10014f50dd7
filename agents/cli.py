"""``sawyer-grasp evaluate``, ``train`` and ``predictor``: policies on SawyerGrasp-v0."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from analytic_planner.cli_args import nonnegative_int, positive_int
from sawyer_grasp_common.errors import InputError
from scaleout.cli import backend_args as _backend_args
from scaleout.cli import candidate_rounds_arg

if TYPE_CHECKING:
    from agents.predictor import GraspTable
    from analytic_planner.learned import SuccessModel


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``evaluate`` to the ``sawyer-grasp`` parser."""
    e = sub.add_parser(
        "evaluate",
        help="a policy's success on SawyerGrasp-v0, with 95%% intervals, overall and per object",
        description=(
            "Run --episodes seeded episodes (episode i uses seed S + i, so every policy meets "
            "the same objects, poses and calibration errors) and print the success rate with "
            "its 95% Wilson interval, overall and per object, and each policy after the first "
            "against the first, episode by episode (won, lost, sign test). Policies: random, "
            "analytic:METRIC (the best offered candidate by gravity, ferrari_canny, "
            "robust_force_closure or combined, ranked as 'plan' ranks), predictor:MODEL (the "
            "offered candidate a success model from 'sawyer-grasp predictor' rates highest; "
            "predictor:shipped is the shipped one), pretrained (the best shipped policy on "
            "held-out objects: pretrained:select-residual-slots), "
            "pretrained:residual-camera (the shipped residual policy that reads the camera's "
            "pose cue), pretrained:select-residual-slots (the shipped policy that chooses and "
            "corrects, reading the pose cue and the success model's P of each slot), "
            "pretrained:select-slots (the shipped policy that only chooses, reading the success "
            "model's P of each slot), pretrained:select-residual-mlp (the shipped policy of the "
            "first rows of the README's results, without the pose cue), a "
            "model.zip from 'sawyer-grasp train', and oracle (tries every offered candidate in "
            "simulation and takes one that succeeds: the upper bound of selection), and "
            "oracle:residual (as oracle, also trying each candidate with a few random small "
            "pose residuals: how much residuals could add), and corrected:METRIC (as "
            "analytic:METRIC, aimed where the wrist camera sees the object; needs --pose-cue "
            "camera). Give "
            "several --policy to compare them on the same episodes; --backend spreads the "
            "episodes over workers with the same results."
        ),
    )
    e.add_argument("--policy", action="append", required=True, help="policy (repeatable)")
    e.add_argument(
        "--objects", default="bundled", help="bundled, random_urdfs[:train|:test], or a folder"
    )
    e.add_argument("--episodes", type=positive_int, default=20, help="episodes per policy (20)")
    e.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the first episode (0)")
    e.add_argument("--place", action="store_true", help="success needs placing upright too")
    e.add_argument("--json", action="store_true", help="print one JSON object per policy")
    e.add_argument(
        "--pose-cue",
        choices=("none", "camera"),
        default="none",
        help=(
            "camera: the env also looks at the object with the wrist camera, for policies that "
            "read it (a model trained with it gets it anyway)"
        ),
    )
    candidate_rounds_arg(e)
    _backend_args(e)
    e.set_defaults(func=_cmd_evaluate)
    t = sub.add_parser(
        "train",
        help="train a stable-baselines3 policy on SawyerGrasp-v0",
        description=(
            "Train PPO, SAC or MaskablePPO with the hyperparameters of "
            "agents/hyperparams/ALGO.yml (section SawyerGrasp-v0-ACTION_MODE; override with "
            "--hp key=value). Writes the run folder: model.zip, config.json (resolved config and "
            "git revision), TensorBoard logs (tb/), checkpoints/, and evaluations on the held-out "
            "--eval-objects (eval/, best/)."
        ),
    )
    t.add_argument("--algo", choices=("ppo", "sac", "maskable_ppo"), default="ppo")
    t.add_argument(
        "--action-mode",
        choices=("select_residual", "select", "residual"),
        default="select_residual",
    )
    t.add_argument("--timesteps", type=positive_int, help="environment steps (the file's)")
    t.add_argument("--n-envs", type=positive_int, help="worker processes (the file's)")
    t.add_argument("--seed", type=nonnegative_int, default=0, help="seed (0)")
    t.add_argument("--objects", default="random_urdfs:train", help="training objects")
    t.add_argument("--eval-objects", default="random_urdfs:test", help="held-out objects")
    t.add_argument("--eval-freq", type=positive_int, default=2048, help="steps between evaluations")
    t.add_argument("--eval-episodes", type=positive_int, default=20, help="episodes per evaluation")
    t.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE", help="hyperparameter")
    t.add_argument(
        "--warm-start",
        metavar="MODEL",
        help=(
            "behaviour-clone a success model's choices (a 'sawyer-grasp predictor' file, or "
            "'shipped'), or corrected:METRIC's camera-corrected residual (with --pose-cue "
            "camera), before RL"
        ),
    )
    t.add_argument(
        "--bc-episodes", type=positive_int, default=400, help="episodes to clone from (400)"
    )
    t.add_argument(
        "--pose-cue",
        choices=("none", "camera"),
        default="none",
        help="camera: the observation shows the wrist camera's view of the calibration error",
    )
    t.add_argument(
        "--slot-model",
        metavar="MODEL",
        help=(
            "a success model ('sawyer-grasp predictor' file, or 'shipped') whose P(success) "
            "of each offered candidate the observation carries"
        ),
    )
    t.add_argument(
        "--policy-arch",
        choices=("mlp", "slots"),
        default="mlp",
        help=(
            "slots: one network shared by the offered slots scores each and gives its residual "
            "(agents/slot_policy.py; PPO in select_residual, or maskable_ppo in select: scores "
            "alone); mlp: one MLP over the whole observation (mlp)"
        ),
    )
    t.add_argument(
        "--checkpoint-freq",
        type=positive_int,
        help=(
            "environment steps between checkpoints, over all workers (4096; with --resume, "
            "the run's own unless given)"
        ),
    )
    t.add_argument("--out", help="run folder to make")
    t.add_argument(
        "--resume",
        metavar="RUN",
        help=(
            "continue the run folder RUN to --timesteps steps in all, from its furthest "
            "checkpoint, with its own settings (a long run in several sittings; the other "
            "settings may not be given)"
        ),
    )
    t.set_defaults(func=_cmd_train)
    t.set_defaults(run_defaults={name: t.get_default(name) for name in _RUN_SETTINGS})
    _register_predictor(sub)


def _register_predictor(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "predictor",
        help="train the learned grasp-success model on 'sawyer-grasp dataset' folders",
        description=(
            "Train a small MLP predicting P(success) of an offered candidate from its features "
            "and its object's size, on the simulated outcomes of --data folders (a seeded "
            "fifth of the objects held out for early stopping and calibration), and write it "
            "as a numpy model file for 'evaluate --policy predictor:PATH' and 'plan --metric "
            "learned --model PATH'. With --eval-data (a dataset made with --episodes on "
            "held-out objects), compare its top-1 choice with each analytic metric's and the "
            "oracle's on the same episodes, and give each score's AUC."
        ),
    )
    p.add_argument("--data", action="append", required=True, help="dataset folder (repeatable)")
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument("--eval-data", help="held-out dataset folder (made with --episodes)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed (0)")
    p.add_argument("--epochs", type=positive_int, help="training steps at most (1500)")
    p.add_argument(
        "--geometry",
        action="store_true",
        help="also learn from what the pads meet (analytic_planner.pad_geometry: pad cover, "
        "pressed patch, tilt, relief, height, gravity's lever, width profile); needs datasets "
        "of row version 2",
    )
    p.add_argument("--png", help="reliability diagram to write")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=_cmd_predictor)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from agents.evaluate import evaluate, table
    from agents.policies import policy_named
    from analytic_planner.progress import progress_bar
    from sawyer_grasp_common.parallel import Backend
    from sawyer_grasp_env.sim.process import c_stdout_to_stderr

    c_stdout_to_stderr()
    for name in args.policy:
        policy_named(name)  # refuse a bad name before any episode runs
    backend = Backend(args.backend, args.workers, args.address)
    env: dict[str, Any] = {"pose_cue": "camera"} if args.pose_cue == "camera" else {}
    env["candidate_rounds"] = args.candidate_rounds
    results = []
    for name in args.policy:
        with progress_bar(args.episodes, name) as advance:
            results.append(
                evaluate(
                    name,
                    args.objects,
                    args.episodes,
                    args.seed,
                    args.place,
                    advance,
                    backend,
                    **env,
                )
            )
    if args.json:
        out = [r.to_json() for r in results]
        print(json.dumps(out[0] if len(out) == 1 else out, indent=2))
    else:
        print(table(results))
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    import sys

    from agents.algorithms import require_rl
    from agents.train import TrainConfig, check_hyperparameters, parse_overrides, train
    from sawyer_grasp_env.sim.process import c_stdout_to_stderr

    require_rl()  # before any folder is made
    c_stdout_to_stderr()
    if args.resume is not None:
        return _cmd_resume(args)
    if args.out is None:
        raise InputError("train needs --out RUN (a new run folder) or --resume RUN")
    config = TrainConfig(
        algo=args.algo,
        action_mode=args.action_mode,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        objects=args.objects,
        eval_objects=args.eval_objects,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        **({} if args.checkpoint_freq is None else {"checkpoint_freq": args.checkpoint_freq}),
        overrides=parse_overrides(args.hp),
        warm_start=args.warm_start,
        bc_episodes=args.bc_episodes,
        pose_cue=args.pose_cue,
        slot_model=args.slot_model,
        policy_arch=args.policy_arch,
    )
    check_hyperparameters(config)  # every input checked before the run folder is made
    path = train(config, Path(args.out), progress_bar=sys.stderr.isatty())
    print(f"wrote {path}")
    return 0


#: train's options that set up a new run; --resume takes the run's own.
_RUN_SETTINGS = (
    "algo",
    "action_mode",
    "n_envs",
    "seed",
    "objects",
    "eval_objects",
    "eval_freq",
    "eval_episodes",
    "hp",
    "warm_start",
    "bc_episodes",
    "pose_cue",
    "slot_model",
    "policy_arch",
    "out",
)


def _cmd_resume(args: argparse.Namespace) -> int:
    import sys

    from agents.train import resume

    given = [name for name in _RUN_SETTINGS if getattr(args, name) != args.run_defaults[name]]
    if given:
        flags = ", ".join("--" + name.replace("_", "-") for name in given)
        raise InputError(
            f"--resume continues a run with the settings it was made with; {flags} cannot "
            "be given with it"
        )
    if args.timesteps is None:
        raise InputError("--resume needs --timesteps: the environment steps to reach in all")
    path = resume(
        Path(args.resume),
        args.timesteps,
        checkpoint_freq=args.checkpoint_freq,
        progress_bar=sys.stderr.isatty(),
    )
    print(f"wrote {path}")
    return 0


def _cmd_predictor(args: argparse.Namespace) -> int:
    import dataclasses
    import shlex
    import sys

    from agents.predictor import FitConfig, fit_model, read_grasps
    from analytic_planner.learned import save_model
    from analytic_planner.outputs import atomic_outputs, check_writable

    out = Path(args.out)
    check_writable({"--out": out, "--png": args.png})
    data = read_grasps([Path(d) for d in args.data], geometry=args.geometry)
    held_out = read_grasps([Path(args.eval_data)], args.geometry) if args.eval_data else None
    config = FitConfig(seed=args.seed)
    if args.epochs:
        config = dataclasses.replace(config, epochs=args.epochs)
    command = "sawyer-grasp " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    model = fit_model(data, config, {"data": args.data, "command": command})
    report = _predictor_report(model, held_out)
    model = dataclasses.replace(model, record={**model.record, **report["record"]})
    with atomic_outputs() as outputs:
        save_model(model, outputs.path(out))
        if args.png:
            from agents.predictor_plots import reliability_png

            reliability_png(model, data, held_out, outputs.path(args.png))
    if args.json:
        print(json.dumps(_strict(report["json"]), indent=2, allow_nan=False))
    else:
        print(report["text"])
        print(f"wrote {out}")
    return 0


def _predictor_report(model: SuccessModel, held_out: GraspTable | None) -> dict[str, Any]:
    """The printed text, the --json record and the facts added to the model file's record."""
    from agents import offline
    from agents.predictor import brier

    rec = model.record
    lines = [
        f"trained on {rec['rows']} candidates of {rec['objects']} objects (success rate "
        f"{rec['success_rate']:.2f}); held-out objects: Brier {rec['heldout_brier']:.3f}, "
        f"AUC {rec['heldout_auc']:.3f}"
    ]
    record: dict[str, Any] = {}
    js: dict[str, Any] = {"training": rec}
    if held_out is not None:
        results = offline.compare(held_out, {"predictor": model})
        p = model.predict(held_out.X)
        record["eval_brier"] = brier(p, held_out.y)
        record["eval"] = {r.policy: {"success_rate": r.rate, "auc": r.auc} for r in results}
        lines += [
            f"evaluation episodes: Brier {record['eval_brier']:.3f}",
            offline.table(results),
        ]
        js["evaluation"] = {
            r.policy: {
                "success_rate": r.rate,
                "ci95": list(r.ci95),
                "episodes": len(r.success),
                "auc": r.auc,
            }
            for r in results
        }
    return {"text": "\n".join(lines), "json": js, "record": record}


def _strict(value: Any) -> Any:
    """``value`` with every NaN (an AUC of one-class labels) replaced by None, for strict JSON."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    return value
