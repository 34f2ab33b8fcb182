"""``ballbot simulate``: one recovery from an initial tilt (JSON summary,
time plot, HTML replay)."""

import json
from pathlib import Path

from .common import (
    add_config_option,
    add_controller_option,
    config_from,
    controller_policy,
    number_arg,
)


def add_simulate_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate", help="simulate one recovery from an initial tilt",
        description="Tilt the settled robot by BETA toward ALPHA (zero velocity), simulate, "
                    "and judge the outcome. Writes recovery.png (tilt, wheel speeds and torques "
                    "against time), replay.html (a self-contained Meshcat replay) and "
                    "result.json into --out.")
    add_controller_option(p)
    p.add_argument("--policy", type=Path,
                   help="policy file for --controller compound (default: the shipped "
                        "training/policies/compound_ddpg.pt)")
    p.add_argument("--alpha", type=number_arg("alpha"), default=0.0,
                   help="tilt direction in degrees from world +x about +z (default: 0)")
    p.add_argument("--beta", type=number_arg("beta"), required=True,
                   help="initial inclination in degrees, 0 to 60")
    p.add_argument("--duration", type=number_arg("duration"), default=None,
                   help="simulated seconds (default: episode.duration of the config)")
    p.add_argument("--out", type=Path, help="folder for recovery.png, replay.html, result.json")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--no-replay", action="store_true", help="skip the HTML replay")
    p.add_argument("--plot-horizon", type=number_arg("plot horizon"), default=None,
                   help="seconds shown in recovery.png (default: the whole episode)")
    add_config_option(p)
    p.set_defaults(func=run_simulate)


def run_simulate(args) -> int:
    from ..plots import plot_recovery
    from ..policy import load_policy
    from ..recovery import EpisodeRunner, check_episode_args, replay_html

    config = config_from(args)
    duration = config.episode.duration if args.duration is None else args.duration
    check_episode_args(args.controller, args.alpha, args.beta, duration)
    path = controller_policy(args.controller, args.policy)
    policy = None if path is None else load_policy(path)
    html = None
    if args.out is not None and not args.no_replay:
        result, html = replay_html(config, args.controller, args.alpha, args.beta, duration,
                                   policy)
    else:
        runner = EpisodeRunner(config, args.controller, policy)
        result = runner.run(args.alpha, args.beta, duration)
    summary = result.summary()
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        plot_recovery(result, args.out / "recovery.png", horizon=args.plot_horizon)
        if html is not None:
            (args.out / "replay.html").write_text(html)
        (args.out / "result.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary))
    else:
        outcome = "recovered" if result.recovered else (
            f"fell ({result.fall_reason}) at {result.fall_time_s:.2f} s" if result.fell
            else "did not settle")
        print(f"{args.controller}: alpha {args.alpha:g} deg, beta {args.beta:g} deg -> "
              f"{outcome}; max tilt {result.max_tilt_deg:.2f} deg, final "
              f"{result.final_tilt_deg:.2f} deg; {result.real_time_factor:.1f}x real time")
        m = result.controller_stats or {}
        if m.get("solves"):
            print(f"mpc: {m['solves']} QPs ({m['unconstrained']} with no limit active), "
                  f"median {m['median_ms']:.2f} ms, 95th percentile {m['p95_ms']:.2f} ms, "
                  f"max {m['max_ms']:.2f} ms; {m['failures']} horizon QPs infeasible (limits "
                  "met at the first step only)")
        elif m.get("median_ms") is not None:
            print(f"{args.controller}: {m['updates']} updates, median {m['median_ms']:.2f} ms, "
                  f"95th percentile {m['p95_ms']:.2f} ms, max {m['max_ms']:.2f} ms; "
                  f"{m['switches']} plan choices")
        if args.out is not None:
            print(f"wrote {args.out}/recovery.png, result.json"
                  + ("" if html is None else ", replay.html"))
    return 0
