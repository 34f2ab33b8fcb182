"""What the ``ballbot`` commands share: the one-line parser and errors, and
the options several of them take (--config, the grid, the backend, --policy).

Only argument handling and printing; nothing here imports another command
module, so every ``cli/<command>.py`` imports this one and no other.
"""

import argparse
import math
import sys
from pathlib import Path

from .. import controllers

EXIT_USAGE = 2


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (and exit 2)."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        sys.exit(EXIT_USAGE)


class UserError(Exception):
    """A problem with what the user asked for: reported in one line."""


def user_errors():
    """The exception types that mean bad input rather than a bug."""
    from ..cells import CellsError
    from ..controllers.library import LibraryFileError
    from ..params import ConfigError
    from ..recovery import EpisodeInputError

    types = [ConfigError, EpisodeInputError, CellsError, UserError, FileNotFoundError,
             LibraryFileError]
    # A policy file's error can only come from its module, which imports torch
    # (2 s): taken where the command imported it, not imported for the handler.
    policy_file = sys.modules.get("ballbot_drake.policy_file")
    if policy_file is not None:
        types.append(policy_file.PolicyFileError)
    return tuple(types)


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


# --- --config ------------------------------------------------------------------

def add_config_option(parser) -> None:
    parser.add_argument("--config", type=Path, metavar="FILE",
                        help="YAML file overriding the default parameters "
                             "(see ballbot_drake/params.py)")


def config_from(args):
    """The project configuration --config names (the defaults without it)."""
    from ..params import load_config

    return load_config(args.config)


# --- the recovery-map grid and backend (recovery-map, compare, demo) ------------

def workers_arg(text: str) -> int:
    """An argparse type: a worker count, at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"workers must be an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"workers must be at least 1, got {value}")
    return value


def add_grid_options(p, alpha_step=30.0, beta_max=24.0, beta_step=2.0) -> None:
    p.add_argument("--alpha-step", type=number_arg("alpha-step", True), default=alpha_step,
                   help="degrees between tilt directions, over [0, 360) (default: %(default)s)")
    p.add_argument("--beta-max", type=number_arg("beta-max", True), default=beta_max,
                   help="largest initial inclination in degrees, at most 60 "
                        "(default: %(default)s)")
    p.add_argument("--beta-step", type=number_arg("beta-step", True), default=beta_step,
                   help="degrees between inclinations, from beta-step to beta-max "
                        "(default: %(default)s)")
    p.add_argument("--duration", type=number_arg("duration", True), default=None,
                   help="seconds per episode (default: episode.duration of the config)")


def add_symmetry_option(p, default: bool = False) -> None:
    p.add_argument("--symmetry", action=argparse.BooleanOptionalAction, default=default,
                   help="run one direction of each orbit of the robot's symmetry (turns by "
                        "120 deg, mirrors through the wheels) and give its outcomes to the "
                        "others: 3 of 12 directions on a 30-deg grid; refused (exit 2) where "
                        "the model, controller or truth section is not symmetric; "
                        "docs/time_step.md has how it was checked (default: %(default)s)")


def add_backend_options(p) -> None:
    from ..cells import BACKENDS

    p.add_argument("--workers", type=workers_arg, default=None,
                   help="parallel workers (default: one a core)")
    p.add_argument("--backend", choices=BACKENDS, default="process",
                   help="process: a local process pool; ray: Ray actors on a local Ray or a "
                        "cluster (pip install '.[ray]') (default: %(default)s)")
    p.add_argument("--ray-address", default=None,
                   help="address of an existing Ray cluster, e.g. ray://head:10001 or auto")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def grid_from(args):
    """The maps.Grid of --alpha-step, --beta-max, --beta-step."""
    from ..maps import Grid

    return Grid(args.alpha_step, args.beta_max, args.beta_step)


def duration_from(args, config) -> float:
    """--duration, or the config's episode.duration."""
    return config.episode.duration if args.duration is None else args.duration


def backend_from(args) -> dict:
    """--workers, --backend, --ray-address, --no-progress as maps.run_map's keywords."""
    return {"workers": args.workers, "backend": args.backend,
            "ray_address": args.ray_address, "progress": not args.no_progress}


def add_controller_option(p, default: str = "lqr", what: str = "the controller") -> None:
    """--controller, its choices and help from the registry (``controllers``)."""
    choices = controllers.names(cli=True)
    p.add_argument("--controller", choices=choices, default=default,
                   help=f"{what}: " + "; ".join(f"{n}: {controllers.get(n).summary}"
                                                for n in choices)
                   + " (default: %(default)s)")


def controller_policy(controller: str, policy) -> Path | None:
    """--policy for --controller: the shipped policy by default for a
    controller that takes one (``policy_path_from``); refused for the others."""
    if controllers.get(controller).takes_policy:
        return policy_path_from(policy)
    if policy is not None:
        takers = [n for n in controllers.names(cli=True) if controllers.get(n).takes_policy]
        raise UserError(f"--policy is only used with --controller {' or '.join(takers)}")
    return None


def policy_path_from(policy) -> Path:
    """--policy of the compound controller's maps: the shipped policy without it;
    it must exist."""
    from ..maps import MapError
    from ..paths import DEFAULT_POLICY

    policy = DEFAULT_POLICY if policy is None else Path(policy)
    if not policy.is_file():
        raise MapError(f"policy file not found: {policy} (train one with `ballbot train`, "
                       "or pass --policy)")
    return policy


def print_map_summary(summary: dict, file=None) -> None:
    """One map's summary (``MapResult.summary()``) in two lines."""
    file = file or sys.stdout
    edges = summary["recovery_edge_by_alpha"]
    print(f"{summary['controller']}: recovered {summary['recovered_cells']}/"
          f"{summary['cells']} cells ({summary['recovered_fraction']:.1%}), area "
          f"{summary['recovered_area_deg2']:.0f} of {summary['grid_area_deg2']:.0f} deg^2",
          file=file)
    print("  recovery edge by alpha (deg): "
          + ", ".join(f"{a}: {b:g}" for a, b in edges.items()), file=file)
