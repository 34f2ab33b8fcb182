"""The ``ballbot`` command.

    ballbot simulate   one recovery: JSON summary, time plot, HTML replay
    ballbot design     the LQR design (A, B, K, closed-loop poles)
    ballbot diagrams   render every diagram the project builds to SVG
    ballbot train      DDPG training (see training/configs/*.yaml)
    ballbot evaluate   run a saved policy on a gymnasium environment
    ballbot recovery-map   the initial tilts a controller recovers from
    ballbot compare    LQR and compound maps side by side
    ballbot demo       the main job: maps, comparison, time figures, replays

Bad input (an unknown option or controller, an impossible tilt, a bad config
file, a corrupt policy) exits with status 2 and one line on stderr.
"""

import argparse
import json
import math
import sys
from pathlib import Path

from . import __version__

EXIT_USAGE = 2


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (and exit 2)."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        sys.exit(EXIT_USAGE)


class UserError(Exception):
    """A problem with what the user asked for: reported in one line."""


def _user_errors():
    """The exception types that mean bad input rather than a bug."""
    from .params import ConfigError
    from .recovery import EpisodeInputError
    from .sweep import SweepError

    types = [ConfigError, EpisodeInputError, SweepError, UserError, FileNotFoundError]
    try:
        from .training.policy_io import PolicyFileError

        types.append(PolicyFileError)
    except ImportError:  # pragma: no cover - torch missing
        pass
    return tuple(types)


def _add_config(parser):
    parser.add_argument("--config", type=Path, metavar="FILE",
                        help="YAML file overriding the default parameters "
                             "(see ballbot_drake/params.py)")


def number_arg(kind: str, positive: bool = False):
    """An argparse type: a finite number (and above zero if ``positive``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{kind} must be finite, got {text!r}")
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"{kind} must be a positive number, got {text!r}")
        return value

    return parse


def _load_config(args):
    from .params import load_config

    return load_config(args.config)


def _resolve_policy(controller: str, policy: Path | None):
    from .paths import DEFAULT_POLICY

    if controller != "compound":
        if policy is not None:
            raise UserError("--policy is only used with --controller compound")
        return None
    if policy is None:
        if not DEFAULT_POLICY.is_file():
            raise UserError(f"the compound controller needs --policy (no shipped policy "
                            f"at {DEFAULT_POLICY})")
        policy = DEFAULT_POLICY
    if not Path(policy).is_file():
        raise UserError(f"policy file not found: {policy}")
    from .policy import load_policy

    return load_policy(policy)


# --- simulate ---------------------------------------------------------------

def add_simulate_parser(subparsers):
    p = subparsers.add_parser(
        "simulate", help="simulate one recovery from an initial tilt",
        description="Tilt the settled robot by BETA toward ALPHA (zero velocity), simulate, "
                    "and judge the outcome. Writes recovery.png (tilt and motor speeds "
                    "against time), replay.html (a self-contained Meshcat replay) and "
                    "result.json into --out.")
    p.add_argument("--controller", choices=("passive", "lqr", "compound"), default="lqr",
                   help="passive: drives off; lqr: the balance LQR; compound: LQR plus "
                        "the DDPG residual (default: %(default)s)")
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
    _add_config(p)
    p.set_defaults(func=run_simulate)


def run_simulate(args) -> int:
    from .recovery import EpisodeRunner, check_episode_args, replay_html

    config = _load_config(args)
    duration = config.episode.duration if args.duration is None else args.duration
    check_episode_args(args.controller, args.alpha, args.beta, duration)
    policy = _resolve_policy(args.controller, args.policy)
    html = None
    if args.out is not None and not args.no_replay:
        result, html = replay_html(config, args.controller, args.alpha, args.beta, duration,
                                   policy)
    else:
        runner = EpisodeRunner(config, args.controller, policy)
        result = runner.run(args.alpha, args.beta, duration)
    summary = result.summary()
    if args.out is not None:
        from .plots import plot_recovery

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
        if args.out is not None:
            print(f"wrote {args.out}/recovery.png, result.json"
                  + ("" if html is None else ", replay.html"))
    return 0


# --- design -----------------------------------------------------------------

def add_design_parser(subparsers):
    p = subparsers.add_parser(
        "design", help="print the LQR design",
        description="Linearise the planar model (with and without the speed loop) with "
                    "Drake and print A, B, the LQR gain K and the closed-loop poles.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_config(p)
    p.set_defaults(func=run_design)


def run_design(args) -> int:
    import dataclasses

    import numpy as np

    from .control import design_lqr

    design = design_lqr(_load_config(args))
    poles = design.closed_loop_eigenvalues
    if args.json:
        out = {name: np.asarray(getattr(design, name)).tolist()
               for name in ("A_torque", "B_torque", "A", "B", "Q", "R", "K")}
        out["closed_loop_poles"] = [[p.real, p.imag] for p in poles]
        out["planar_params"] = dataclasses.asdict(design.params)
        out["virtual_wheel_speed_gain"] = design.k_v
        print(json.dumps(out))
        return 0
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    print("planar parameters:", design.params)
    print("paper's model (input: torque on phi)\nA_torque =\n", design.A_torque,
          "\nB_torque =", design.B_torque.ravel())
    print(f"design model (input: virtual-wheel target speed; speed-loop gain "
          f"{design.k_v:.3f} N m s/rad)\nA =\n", design.A, "\nB =", design.B.ravel())
    print("K =", design.K.ravel(), " (u = -K x, x = [theta, phi, theta', phi'])")
    print("closed-loop poles:", np.round(poles, 3))
    return 0


# --- diagrams ----------------------------------------------------------------

def add_diagrams_parser(subparsers):
    p = subparsers.add_parser(
        "diagrams", help="render the project's Drake diagrams to SVG",
        description="Render every diagram the project builds (closed loops, the LQR design "
                    "model) to SVG with Graphviz's dot, from GetGraphvizString(). Without "
                    "dot it writes the .dot files and says how to install Graphviz.")
    p.add_argument("--out", type=Path, default=Path("diagrams"), help="output folder")
    _add_config(p)
    p.set_defaults(func=run_diagrams)


def run_diagrams(args) -> int:
    from .docs_diagrams import render_all

    written, missing_dot = render_all(_load_config(args), args.out)
    for path in written:
        print(f"wrote {path}")
    if missing_dot:
        sys.stderr.write("Graphviz's dot was not found: wrote .dot files only. Install it "
                         "(Debian/Ubuntu: apt-get install graphviz; macOS: brew install "
                         "graphviz) and run again for SVGs.\n")
    return 0


# --- main --------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="ballbot",
        description="A ball-balancing robot in Drake: simulate recoveries, design the LQR, "
                    "train and evaluate a DDPG residual, map recovery areas.")
    parser.add_argument("--version", action="version", version=f"ballbot-drake {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    add_simulate_parser(sub)
    add_design_parser(sub)
    add_diagrams_parser(sub)
    try:
        from .training.cli import add_evaluate_parser, add_train_parser
    except ImportError as err:  # pragma: no cover - torch missing
        sys.stderr.write(f"note: train/evaluate unavailable ({err})\n")
    else:
        add_train_parser(sub)
        add_evaluate_parser(sub)
    from .sweep_cli import add_sweep_parsers

    add_sweep_parsers(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if argv is None:  # the command itself: simulate with tcmalloc where installed
        import os

        from .allocator import MALLOC_ENV, reexec_with

        choice = os.environ.get(MALLOC_ENV, "tcmalloc")
        if choice not in ("system", "tcmalloc", "jemalloc"):
            sys.stderr.write(f"ballbot: error: {MALLOC_ENV} must be system, tcmalloc or "
                             f"jemalloc, got {choice!r}\n")
            return EXIT_USAGE
        reexec_with(choice, [sys.executable, "-m", "ballbot_drake", *sys.argv[1:]])
    try:
        return args.func(args)
    except _user_errors() as err:
        message = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        sys.stderr.write(f"ballbot {args.command}: error: {message}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
