"""The ``ballbot`` command (``ballbot_drake.cli:main``, ``python -m ballbot_drake``).

    ballbot simulate   one recovery: JSON summary, time plot, HTML replay
    ballbot design     the LQR design (A, B, K, closed-loop poles)
    ballbot diagrams   render every diagram the project builds to SVG
    ballbot train      DDPG, TD3 or SAC training (see training/configs/*.yaml)
    ballbot evaluate   run a saved policy on a gymnasium environment
    ballbot study      training runs, algorithms x seeds, as tasks (local pool or Ray)
    ballbot recovery-map   the initial tilts a controller recovers from
    ballbot compare    LQR and compound maps side by side
    ballbot demo       the main job: maps, comparison, time figures, replays
    ballbot bound      the physical limit of recovery (trajectory optimisation)
    ballbot robustness the controllers against a robot that differs from their model
    ballbot library    the plans of the library controller (build, info)

One module a command group: ``simulate.py``, ``design.py``, ``diagrams.py``,
``train.py`` (train, evaluate, study), ``maps.py`` (recovery-map, compare),
``bound.py``, ``library.py``, ``robustness.py`` and ``demo.py``, each with its
``add_*_parser(subparsers)`` (which sets
``func``) and its ``run_*(args) -> exit code``; what they share (the
one-line parser and errors, --config, the grid and backend options) is in
``common.py``.  They import ``common`` and the library, never each other;
this module, which puts them together, is imported by none of them.
The ``run_*`` functions import the library's heavy modules (Drake's
simulation, PyTorch, matplotlib, the maps) inside themselves, so that
``ballbot --help`` and a bad option answer in about a second; the
controllers' names and summaries come from the registry (``controllers``),
which loads no PyTorch.

Bad input (an unknown option or controller, an impossible tilt, a bad config
file, a corrupt policy) exits with status 2 and one line on stderr.
"""

import argparse
import sys

from .. import __version__
from .bound import add_bound_parser
from .common import EXIT_USAGE, OneLineParser, user_errors
from .demo import add_demo_parser
from .design import add_design_parser
from .diagrams import add_diagrams_parser
from .library import add_library_parser
from .maps import add_maps_parsers
from .robustness import add_robustness_parser
from .simulate import add_simulate_parser


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="ballbot",
        description="A ball-balancing robot in Drake: simulate recoveries, design the LQR, "
                    "train and evaluate a learned residual, map recovery areas.")
    parser.add_argument("--version", action="version", version=f"ballbot-drake {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    add_simulate_parser(sub)
    add_design_parser(sub)
    add_diagrams_parser(sub)
    try:
        from .train import add_evaluate_parser, add_study_parser, add_train_parser
    except ImportError as err:  # pragma: no cover - torch missing
        sys.stderr.write(f"note: train/evaluate unavailable ({err})\n")
    else:
        add_train_parser(sub)
        add_evaluate_parser(sub)
        add_study_parser(sub)
    add_maps_parsers(sub)
    add_demo_parser(sub)
    add_bound_parser(sub)
    add_library_parser(sub)
    add_robustness_parser(sub)
    parser.commands = sub.choices  # name -> its parser, for main's errors
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # named by the subcommand, whose --help lists what it takes
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    if argv is None:  # the command itself: simulate with tcmalloc where installed
        import os

        from ..allocator import MALLOC_ENV, reexec_with

        choice = os.environ.get(MALLOC_ENV, "tcmalloc")
        if choice not in ("system", "tcmalloc", "jemalloc"):
            sys.stderr.write(f"ballbot: error: {MALLOC_ENV} must be system, tcmalloc or "
                             f"jemalloc, got {choice!r}\n")
            return EXIT_USAGE
        reexec_with(choice, [sys.executable, "-m", "ballbot_drake", *sys.argv[1:]])
    try:
        return args.func(args)
    except user_errors() as err:
        message = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        sys.stderr.write(f"ballbot {args.command}: error: {message}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except BrokenPipeError:  # e.g. `ballbot design --json | head`: the reader left
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
