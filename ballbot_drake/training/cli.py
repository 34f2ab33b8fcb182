"""``python -m ballbot_drake.training.cli train|evaluate ...``: the ``train``
and ``evaluate`` subcommands alone.

They live in ``ballbot_drake/cli/train.py`` with the other commands (the
``ballbot`` command adds them with ``add_train_parser`` and
``add_evaluate_parser``); this module runs them without the rest and keeps
the names it used to define importable from here.

Exit codes: 0 done, 2 a problem with the input (config, env id, checkpoint,
policy file), 130 interrupted by Ctrl-C (after saving a checkpoint).
"""

import argparse
import sys

from ballbot_drake.cli.train import (  # noqa: F401  (the names this module held)
    DEFAULT_CONFIGS,
    DEFAULT_ENV,
    add_evaluate_parser,
    add_train_parser,
    default_config,
    run_evaluate,
    run_train,
)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="ballbot", description="DDPG training tools")
    subparsers = parser.add_subparsers(dest="command", required=True)
    add_train_parser(subparsers)
    add_evaluate_parser(subparsers)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
