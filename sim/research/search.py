"""`make search`: Optuna over the CHOICE values and protocol variants, on the tuning seeds only.

Each trial picks a setting from `SPACE` (booleans for the protocol variants of
`model.params.LearningParams`, a few values for the numeric CHOICE fields, the front laser
region's offset), runs exp1 and exp2 (exp2 continuing exp1's network) without the safety limiter
and exp3 (a new network) at each tuning seed (0-4; a validation seed is refused), and scores it
as the target reads (docs/results.md): the worst time in band over the last 500 s of the exp1 and exp2 runs,
less ``--collision-penalty`` per collision in any run and ``--cul-de-sac-penalty`` per
cul-de-sac an exp3 run does not leave (exp3's band is not scored); the robot drives at
``--forward-speed`` and ``--turn-rate`` (the simulator's defaults unless given). The study lives
in ``out/search/study.db`` (SQLite) under a name that holds the duration, the seeds, the two
penalties, a digest of `SPACE` and any speeds other than the defaults, so a later call with the
same space and objective continues
it; the first trial of a new study is the defaults. The space is discrete and the runs are
deterministic, so a trial that draws a setting already measured in the study is answered from
that trial's runs, not run again; a continued study's sampler is seeded with ``--sampler-seed``
plus the trials it holds, so that it does not draw the first call's settings again. At the end the best trial is printed as
``--set`` arguments for `make evaluate`, where it is then judged on the validation seeds.

    python -m sim.research.search --trials 20 --jobs 2
"""

from __future__ import annotations

import hashlib
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from model.params import DEFAULT, ControllerParams
from sim import cli
from sim.research.departures import Setting, override
from sim.research.report import TUNING_SEEDS
from sim.world.laser import FRONT_OF_BODY_M, FRONT_OFFSET_M
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S

__all__ = ["SPACE", "assignments", "objective_value", "measured_before", "continued_sampler",
           "main"]

# name -> the values a trial may take (the first is the default); "front_offset_m" is the
# simulator's, every other name a `--set` field
SPACE: dict[str, tuple] = {
    "learning.interrupt_on_winner_change": (False, True),
    "learning.regime_from_start": (True, False),
    "learning.regime_from_layer1": (False, True),
    "learning.turn_from_start": (True, False),
    "learning.away_first": (True, False),
    "activity.hysteresis": (2048, 0, 1024, 4096),
    "activity.decay_shift": (8, 9, 10),
    "learning.start_hold_ms": (1000, 0, 300, 600, 2000),
    "learning.relearn_after_ms": (40000, 0, 10000, 20000),
    "learning.turn_small_difference_na": (1.5, 0.75, 3.0),
    "receptors.isi_at_zero_ms": (160.0, 159.0),
    "learning.forward_stop_m": (0.7, 0.0, 0.5, 0.6),
    "learning.epoch_ms": (4000, 2000, 3000),
    "front_offset_m": (FRONT_OFFSET_M, FRONT_OF_BODY_M, 0.4),
}
# the turn regime bounds follow the layer-1 side classes that the ISI at zero places
_BOUNDS = {159.0: (0.95, 1.15), 160.0: (0.9, 1.1)}


def _check_defaults() -> None:
    for name, values in SPACE.items():
        if name == "front_offset_m":
            continue
        section, field = name.split(".")
        if getattr(getattr(DEFAULT, section), field) != values[0]:
            raise AssertionError(f"SPACE[{name!r}] must start with the default")


def assignments(choice: dict) -> tuple[list[str], float]:
    """The ``--set`` assignments and the front offset of a trial's ``choice`` (name -> value)."""
    sets = []
    for name, value in choice.items():
        if name == "front_offset_m":
            continue
        text = "true" if value is True else "false" if value is False else repr(value)
        sets.append(f"{name}={text}")
    near, far = _BOUNDS[float(choice["receptors.isi_at_zero_ms"])]
    sets += [f"learning.turn_near_m={near!r}", f"learning.turn_far_m={far!r}"]
    return sets, float(choice["front_offset_m"])


def _params(sets: list[str]) -> ControllerParams:
    params = DEFAULT
    for s in sets:
        params = override(params, s)
    return params


def _tuning_runs(params: ControllerParams, seed: int, duration_s: float,
                 front_offset_m: float, speeds: tuple[float, float]) -> list[dict]:
    """exp1 then exp2 on exp1's network, then exp3 on a new one, at ``seed``, no limiter, no
    files: per run the arena, in band over the last 500 s, collisions, the cul-de-sacs it has
    and those it left."""
    from model.controller import make_controller
    from sim.loop import run_experiment
    sensors = Setting(front_offset_m=front_offset_m).sensors()
    out = []
    for arena in ("exp1", "exp2", "exp3"):
        if arena != "exp2":
            ctrl = make_controller("golden", seed=seed, params=params)
        s = run_experiment(arena, ctrl, duration_s=duration_s, seed=seed, sensors=sensors,
                           forward_speed=speeds[0], turn_rate=speeds[1],
                           limiter=False).summary()
        out.append({"seed": seed, "arena": arena,
                    "in_band_last_500s": s["in_band_fraction_last_500s"],
                    "collisions": s["collisions"],
                    "regions": len(s["regions"]),
                    "escaped": sum(v["escaped"] for v in s["regions"].values())})
    return out


def objective_value(runs: list[dict], *, collision_penalty: float,
                    cul_de_sac_penalty: float) -> float:
    """The worst in band over the exp1 and exp2 ``runs``, less ``collision_penalty`` per
    collision in any run and ``cul_de_sac_penalty`` per cul-de-sac not left."""
    return (min(r["in_band_last_500s"] for r in runs if r["arena"] in ("exp1", "exp2"))
            - collision_penalty * sum(r["collisions"] for r in runs)
            - cul_de_sac_penalty * sum(r["regions"] - r["escaped"] for r in runs))


def measured_before(trials, choice: dict):
    """The first completed trial of ``trials`` (Optuna's) that ran the setting ``choice``, or
    None."""
    import optuna
    for t in trials:
        if t.state == optuna.trial.TrialState.COMPLETE and t.params == choice:
            return t
    return None


def continued_sampler(study, seed: int):
    """Optuna's TPE sampler for ``study``, seeded with ``seed`` plus the trials it holds."""
    import optuna
    return optuna.samplers.TPESampler(seed=seed + len(study.trials))


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.search", description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=cli.positive_int, required=True, help="trials to add")
    p.add_argument("--seeds", default=",".join(map(str, TUNING_SEEDS)),
                   help="comma-separated tuning seeds (default 0-4; 5 and above are refused)")
    p.add_argument("--duration", type=cli.duration, default=1500.0, help="model s per run")
    p.add_argument("--collision-penalty", type=cli.non_negative, default=0.02,
                   help="subtracted from the objective per collision (default 0.02)")
    p.add_argument("--cul-de-sac-penalty", type=cli.non_negative, default=0.05,
                   help="subtracted per cul-de-sac an exp3 run does not leave (default 0.05)")
    p.add_argument("--jobs", type=cli.positive_int, default=2,
                   help="seeds run at once, each in its own process (default 2)")
    p.add_argument("--forward-speed", type=cli.finite, default=FORWARD_SPEED_M_S,
                   help=f"m/s (default {FORWARD_SPEED_M_S}; part of the study's name)")
    p.add_argument("--turn-rate", type=cli.finite, default=TURN_RATE_RAD_S,
                   help=f"rad/s (default {TURN_RATE_RAD_S}; part of the study's name)")
    p.add_argument("--out", type=cli.writable_dir, default="out/search")
    p.add_argument("--sampler-seed", type=int, default=0)
    args = p.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        p.error(f"--seeds: expected comma-separated integers, not {args.seeds!r}")
    if not seeds or len(set(seeds)) != len(seeds) or any(s not in TUNING_SEEDS for s in seeds):
        p.error(f"--seeds: expected distinct tuning seeds ({TUNING_SEEDS[0]}-"
                f"{TUNING_SEEDS[-1]}), not {args.seeds!r}")
    for flag, value in (("--forward-speed", args.forward_speed), ("--turn-rate", args.turn_rate)):
        if value <= 0:
            p.error(f"{flag}: must be a positive number, not {value!r}")
    _check_defaults()
    import optuna

    storage = f"sqlite:///{Path(args.out).resolve() / 'study.db'}"
    space = hashlib.sha256(repr(sorted(SPACE.items())).encode()).hexdigest()[:8]
    speeds = (args.forward_speed, args.turn_rate)
    name = (f"worst-tuning-exp123-{args.duration:g}s-seeds{'_'.join(map(str, seeds))}"
            f"-penalties{args.collision_penalty:g}_{args.cul_de_sac_penalty:g}-space{space}"
            + ("" if speeds == (FORWARD_SPEED_M_S, TURN_RATE_RAD_S)
               else f"-speeds{speeds[0]:g}_{speeds[1]:g}"))
    study = optuna.create_study(study_name=name, storage=storage, direction="maximize",
                                load_if_exists=True)
    study.sampler = continued_sampler(study, args.sampler_seed)
    if not study.trials:
        study.enqueue_trial({k: v[0] for k, v in SPACE.items()})

    with ProcessPoolExecutor(min(args.jobs, len(seeds)), mp_context=get_context("spawn")) as pool:
        def objective(trial: optuna.Trial) -> float:
            choice = {k: trial.suggest_categorical(k, list(v)) for k, v in SPACE.items()}
            sets, front = assignments(choice)
            earlier = measured_before(trial.study.get_trials(deepcopy=False), choice)
            if earlier is not None:
                trial.set_user_attr("repeat_of", earlier.number)
                runs = earlier.user_attrs["runs"]
            else:
                params = _params(sets)
                futures = [pool.submit(_tuning_runs, params, s, args.duration, front, speeds)
                           for s in seeds]
                runs = [r for f in futures for r in f.result()]
            trial.set_user_attr("runs", runs)
            trial.set_user_attr("sets", sets)
            trial.set_user_attr("front_offset_m", front)
            return objective_value(runs, collision_penalty=args.collision_penalty,
                                   cul_de_sac_penalty=args.cul_de_sac_penalty)

        study.optimize(objective, n_trials=args.trials, show_progress_bar=True)
    best = study.best_trial
    sets, front = best.user_attrs["sets"], best.user_attrs["front_offset_m"]
    runs = best.user_attrs["runs"]
    print(f"{name}: {len(study.trials)} trials in {storage}; best #{best.number}: "
          f"objective {best.value:.3f} (worst exp1/exp2 in band "
          f"{min(r['in_band_last_500s'] for r in runs if r['arena'] != 'exp3'):.1%}, "
          f"{sum(r['collisions'] for r in runs)} collisions over {len(runs)} tuning runs, "
          f"{sum(r['escaped'] for r in runs)} of {sum(r['regions'] for r in runs)} "
          f"cul-de-sacs left)")
    print(" ".join(f"--set {s}" for s in sets)
          + (f" --front-offset {front:g}" if front != FRONT_OFFSET_M else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
