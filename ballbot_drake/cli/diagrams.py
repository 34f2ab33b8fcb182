"""``ballbot diagrams``: every Drake diagram the project builds, as SVG."""

import sys
from pathlib import Path

from .common import add_config_option, config_from


def add_diagrams_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "diagrams", help="render the project's Drake diagrams to SVG",
        description="Render every diagram the project builds (closed loops, the LQR design "
                    "model) to SVG with Graphviz's dot, from GetGraphvizString(). Without "
                    "dot it writes the .dot files and says how to install Graphviz.")
    p.add_argument("--out", type=Path, default=Path("diagrams"), help="output folder")
    add_config_option(p)
    p.set_defaults(func=run_diagrams)


def run_diagrams(args) -> int:
    from ..docs_diagrams import render_all

    written, missing_dot = render_all(config_from(args), args.out)
    for path in written:
        print(f"wrote {path}")
    if missing_dot:
        sys.stderr.write("Graphviz's dot was not found: wrote .dot files only. Install it "
                         "(Debian/Ubuntu: apt-get install graphviz; macOS: brew install "
                         "graphviz) and run again for SVGs.\n")
    return 0
