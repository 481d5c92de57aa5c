"""Run one experiment and write its files: ``python -m sim --arena exp1 --backend golden
--duration 1500 --seed 0 --out out/sim`` writes ``out/sim/exp1-golden/`` (see ``sim.output.files``).

``--protocol paper`` runs the paper's version (`sim.research.departures`: every departure from a
value the paper states restored, the limiter off); the controller's parameters then reach the
golden, float and RTL backends (a board or an oracle keeps its own)."""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

from sim import cli
from sim.world.arena import known_arenas
from model.params import DEFAULT
from sim.research.departures import PROTOCOLS, protocol
from sim.world.laser import FRONT_OF_BODY_M, FRONT_OFFSET_M
from sim.loop import BACKENDS, run_experiment
from sim.output.files import write_run
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S

PARAMETRISED = ("float", "golden", "rtl")   # the backends that take ControllerParams


def controller_with(backend: str, *, seed: int, params):
    """The ``backend``'s controller built from ``params`` (a backend of `PARAMETRISED`)."""
    if backend == "rtl":
        from hdl.verilated.build import DEFAULT_DESIGN
        from hdl.verilated.rtl import RtlController
        return RtlController(design=replace(DEFAULT_DESIGN, params=params, seed=seed))
    from model.controller import make_controller
    return make_controller(backend, seed=seed, params=params)


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim", description=__doc__.splitlines()[0])
    p.add_argument("--arena", default="exp1", type=cli.arena,
                   help=f"a shipped arena ({', '.join(known_arenas())}) or an arena JSON file")
    p.add_argument("--backend", default="golden", choices=BACKENDS,
                   help="controller backend: " + ", ".join(BACKENDS))
    p.add_argument("--duration", type=cli.duration, default=1500.0,
                   help="model seconds (default 1500)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/sim", type=cli.writable_dir,
                   help="output folder (default out/sim)")
    p.add_argument("--period-ms", type=cli.positive_int, default=10,
                   help="physics/sensing period (default 10)")
    p.add_argument("--forward-speed", type=cli.finite, default=FORWARD_SPEED_M_S, help="m/s")
    p.add_argument("--turn-rate", type=cli.finite, default=TURN_RATE_RAD_S, help="rad/s")
    p.add_argument("--front-offset", type=cli.finite, default=None,
                   help=f"m subtracted from the front laser region (default "
                        f"{FRONT_OFFSET_M:g}; {FRONT_OF_BODY_M:.3f}: from the front of the body; "
                        f"0: from the laser)")
    p.add_argument("--protocol", default="defaults",
                   help=f"{' or '.join(PROTOCOLS)} (sim.research.departures; default: defaults)")
    p.add_argument("--noise", type=cli.non_negative, default=1.0,
                   help="scale of the simulator's sensor noise (default 1; 0: none)")
    p.add_argument("--no-limiter", action="store_true",
                   help="drive the controller's command as it is (no sim.world.limiter)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    try:
        setting = protocol(args.protocol)
    except ValueError as e:
        p.error(f"--protocol: {e}")
    if args.front_offset is not None:
        setting = replace(setting, front_offset_m=args.front_offset)
    setting = replace(setting, noise_scale=args.noise, limiter=setting.limiter
                      and not args.no_limiter)
    try:
        sensors = setting.sensors()
    except ValueError as e:
        p.error(f"--front-offset: {e}")
    if setting.params != DEFAULT and args.backend not in PARAMETRISED:
        p.error(f"--protocol {args.protocol} needs a backend that takes the controller's "
                f"parameters ({', '.join(PARAMETRISED)}), not {args.backend!r}")
    # the run's own folder (sim.output.files.write_run), checked before the run
    try:
        cli.writable_dir(str(args.out / f"{Path(args.arena).stem}-{args.backend}"))
    except argparse.ArgumentTypeError as err:
        p.error(f"argument --out: {err}")
    if args.backend == "board":
        port = os.environ.get("SNN_BOARD_PORT", "")
        if not port:
            p.error("backend 'board' needs the serial port: make sim BACKEND=board "
                    "PORT=/dev/ttyUSB1 (or set SNN_BOARD_PORT)")
        if not os.path.exists(port):
            p.error(f"serial port {port!r} (SNN_BOARD_PORT) does not exist")
    controller = (controller_with(args.backend, seed=args.seed, params=setting.params)
                  if setting.params != DEFAULT else args.backend)
    result = run_experiment(args.arena, controller, duration_s=args.duration, seed=args.seed,
                            period_ms=args.period_ms, forward_speed=args.forward_speed,
                            turn_rate=args.turn_rate, progress=not args.no_progress,
                            sensors=sensors, limiter=setting.limiter)
    run_dir = write_run(result, args.out)
    s = result.summary()
    print(f"{run_dir}: {s['model_seconds']:.0f} model s in {s['wall_seconds']:.1f} s; "
          f"in band {s['in_band_fraction']:.1%} "
          f"(last 500 s {s['in_band_fraction_last_500s']:.1%}, "
          f"all round {s['in_band_fraction_last_500s_all_round']:.1%}); "
          f"collisions {s['collisions']} (limiter vetoed {s['limiter']['vetoed_steps']} steps); "
          f"min clearance {s['min_clearance_m']:.3f} m; "
          f"longest stay in the last 500 s {s['longest_stay_last_500s_s']:.0f} s"
          + ("; learned as wanted {as_wanted} of {completed}".format(**s["learned_as_wanted"])
             if s["learned_as_wanted"]["completed"] else ""))
    print(run_dir / "index.html")
    return 0


if __name__ == "__main__":
    sys.exit(main())
