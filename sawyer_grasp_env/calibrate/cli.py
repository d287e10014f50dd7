"""``sawyer-grasp calibrate``: fit the simulator's physical parameters to real trial outcomes."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from analytic_planner.cli_args import nonnegative_int, positive_int
from analytic_planner.outputs import check_writable
from sawyer_grasp_common.errors import InputError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``calibrate`` to the ``sawyer-grasp`` parser."""
    from sawyer_grasp_env.calibrate.params import NAMES

    p = sub.add_parser(
        "calibrate",
        help="fit the simulator's friction, grip force, patch, mass and tag noise to real trials",
        description=(
            "Fit the simulator's uncertain physical parameters (" + ", ".join(NAMES) + ") to "
            "the outcomes of real grasp trials, by maximum likelihood through a surrogate of "
            "the simulated success probabilities (each real grasp simulated at many parameter "
            "settings with common random numbers, coarse then fine). Writes sim-params.yaml "
            "(fitted values, 95% profile-likelihood intervals, the parameters the data cannot "
            "identify, leave-one-grasp-out and leave-one-object-out cross-validation) and a "
            "picture beside it. Use the fit with simulate --params, report --params, dataset "
            "--params, or "
            "gym.make('SawyerGrasp-v0', sim_params=PATH)."
        ),
    )
    p.add_argument(
        "--grasp-data",
        action="append",
        default=[],
        metavar="OBJECT:FILE.npz",
        help="course grasp data with 'results' (OBJECT: bundled name or mesh path); repeatable",
    )
    p.add_argument(
        "--log",
        action="append",
        default=[],
        metavar="LOG.jsonl[:PLAN.json]",
        help="a trial log of 'replay --log' (its plan: the header's, or the one given)",
    )
    p.add_argument("--out", required=True, help="where to write sim-params.yaml")
    p.add_argument(
        "--fit",
        default=",".join(NAMES),
        help="comma-separated parameters to fit (default: all); the rest stay at their defaults",
    )
    p.add_argument("--place", action="store_true", help="outcomes are places (else lifts)")
    p.add_argument(
        "--slot",
        type=int,
        choices=(2, 3, 4),
        default=3,
        help="finger slot of the --grasp-data trials (3); logs carry their plan's",
    )
    p.add_argument(
        "--units",
        type=float,
        default=1.0,
        help="mesh units in metres of the --grasp-data meshes (1; 0.001 for mm)",
    )
    p.add_argument(
        "--profile",
        choices=("fast", "reference"),
        default="fast",
        help="physics profile of the simulated attempts (fast)",
    )
    p.add_argument(
        "--points", type=positive_int, default=64, help="design points of the coarse stage (64)"
    )
    p.add_argument(
        "--refine-points",
        type=nonnegative_int,
        default=32,
        help="design points of the fine stage around the coarse fit (32)",
    )
    p.add_argument(
        "--trials",
        type=positive_int,
        default=2,
        help="simulated trials of each grasp per design point (2)",
    )
    p.add_argument(
        "--check-trials",
        type=positive_int,
        default=10,
        help="direct simulated trials per grasp at the default and at the fit (10)",
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="worker processes (default: the CPU count)",
    )
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of every draw (0)")
    p.set_defaults(func=_cmd_calibrate)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from analytic_planner.progress import progress_bar
    from sawyer_grasp_common.parallel import Backend
    from sawyer_grasp_env.calibrate.design import SimSettings
    from sawyer_grasp_env.calibrate.inputs import from_grasp_data, from_log
    from sawyer_grasp_env.calibrate.params import ParameterSpace
    from sawyer_grasp_env.calibrate.run import (
        CalibrateConfig,
        calibrate,
        observations,
        simulator_design,
    )

    if not args.grasp_data and not args.log:
        raise InputError("give the real outcomes: --grasp-data OBJECT:FILE.npz or --log LOG")
    out = Path(args.out)
    check_writable({"--out": out})
    fit = tuple(n.strip() for n in args.fit.split(",") if n.strip())
    config = CalibrateConfig(
        space=ParameterSpace(fit=fit),
        settings=SimSettings(profile=args.profile, place=args.place),
        points=args.points,
        refine_points=args.refine_points,
        trials=args.trials,
        check_trials=args.check_trials,
        seed=args.seed,
    )
    objects = [from_grasp_data(item, args.units, args.slot) for item in args.grasp_data]
    objects += [from_log(item, args.place) for item in args.log]
    grasps = sum(len(o.tips) for o in objects)
    total = grasps * config.attempts_per_grasp
    print(
        f"calibrate: {grasps} grasps of {len(objects)} object(s), {total} simulated attempts "
        f"({config.points}+{config.refine_points} design points)",
        file=sys.stderr,
    )
    with progress_bar(total, "simulating") as advance:
        done = [0]

        def progress(n: int) -> None:
            done[0] += n
            advance(done[0], total)

        simulate = simulator_design(objects, config, Backend(workers=args.workers), progress)
        result = calibrate(
            observations(objects),
            config,
            simulate,
            stage=lambda s: print(f"calibrate: {s}", file=sys.stderr),
        )
    _write(result, objects, config, args, out)
    print(summary(result, config))
    return 0


def _write(
    result: Any, objects: list[Any], config: Any, args: argparse.Namespace, out: Path
) -> None:
    """sim-params.yaml and its picture, together or not at all."""
    import dataclasses

    import yaml

    from analytic_planner.outputs import atomic_outputs
    from sawyer_grasp_env.calibrate.params import sim_params_document
    from sawyer_grasp_env.calibrate.plots import draw_calibration

    params = result.sim_params()
    extra = {
        "data": [
            {
                "object": o.name,
                "source": o.source,
                "grasps": len(o.tips),
                "trials": int(o.trials.sum()),
            }
            for o in objects
        ],
        "outcome": "place" if args.place else "lift",
        "fit": {
            "parameters": list(config.space.fit),
            "log_likelihood": round(result.fit.log_likelihood, 4),
            "all_values": {
                n: float(v) for n, v in zip(config.space.fit, result.fit.theta, strict=True)
            },
            "design_points": len(result.design),
            "trials_per_point": config.trials,
            "seconds": {k: round(v, 1) for k, v in result.seconds.items()},
            "profile": config.settings.profile,
            "seed": config.seed,
        },
        "cross_validation": [_cv_row(cv) for cv in result.cross_validation],
        "check": {
            "mean_abs_error_surrogate_vs_direct": round(
                float(np.abs(result.predicted_after - result.checked_after).mean()), 4
            ),
            "direct_trials_per_grasp": config.check_trials,
        },
    }
    params = dataclasses.replace(params, extra=extra)
    picture = out.with_suffix(".png")
    with atomic_outputs() as outputs:
        outputs.write_text(out, yaml.safe_dump(sim_params_document(params), sort_keys=False))
        draw_calibration(result, config, outputs.path(picture))
    print(f"wrote {out} and {picture}", file=sys.stderr)


def _cv_row(cv: Any) -> dict[str, Any]:
    def scores(s: Any) -> dict[str, float | None]:
        return {k: (None if math.isnan(v) else round(float(v), 4)) for k, v in vars(s).items()}

    return {
        "folds": f"leave one {cv.folds} out",
        "before": scores(cv.before),
        "after": scores(cv.after),
    }


def summary(result: Any, config: Any) -> str:
    """The fit as a person reads it: values with intervals, then cross-validation."""
    lines = [f"{'parameter':<18} {'fitted':>10} {'95% interval':>24}  unit"]
    for j, prof in enumerate(result.profiles):
        unit = config.space.varied[j].unit
        if prof.identified:
            lo, hi = prof.interval
            value = f"{result.fit.theta[j]:10.4g} {f'[{lo:.4g}, {hi:.4g}]':>24}"
        else:
            value = f"{'not identified by these data':>35}"
        lines.append(f"{prof.name:<18} {value}  {unit}")
    lines.append("")
    lines.append(
        f"{'cross-validation':<26} {'log-lik/trial':>14} {'Brier':>7} {'Spearman':>9} {'MAE':>6}"
    )
    for cv in result.cross_validation:
        for when, s in (("before", cv.before), ("after", cv.after)):
            lines.append(
                f"{f'leave one {cv.folds} out, {when}':<26} {s.log_likelihood:14.3f} "
                f"{s.brier:7.3f} {s.spearman:9.2f} {s.mae:6.3f}"
            )
    check = float(np.abs(result.predicted_after - result.checked_after).mean())
    lines.append("")
    lines.append(
        f"surrogate vs {config.check_trials} direct trials per grasp at the fit: "
        f"mean absolute error {check:.3f}; fit took "
        f"{sum(result.seconds.values()) / 60:.1f} min"
    )
    return "\n".join(lines)
