"""The robustness table of docs/robustness.md from ``ballbot robustness`` folders.

    python benchmarks/robustness_table.py rob/ [rob_dr/ ...] [--markdown docs/robustness.md]
        [--figure docs/figures/robustness.png]

Prints, as Markdown, the recovered fraction of each controller (the rows of
every folder's robustness.json, merged) at each perturbation value, then
each controller's score (the mean over all rows) and its gain over the LQR.
``--markdown FILE`` also reads the rows of the table this script printed
before, as it stands in FILE (for controllers whose folders are not at
hand; a folder's rows win over the file's), and ``--figure PATH`` draws every
row (``plots.plot_robustness``).
"""

import argparse
import json
import re
from pathlib import Path

UNITS = ("deg (sigma)", "N s", "s")  # the other perturbations' values are factors


def rows_from_markdown(text: str) -> list[dict]:
    """The rows of a table this script printed ("| perturbation | value |
    controller ... |", cells "recovered/trials")."""
    rows, controllers = [], None
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[:2] == ["perturbation", "value"]:
            controllers = cells[2:]
            continue
        if controllers is None or len(cells) != 2 + len(controllers):
            controllers = None if not line.startswith("|") else controllers
            continue
        match = re.fullmatch(r"(-?\d+(?:\.\d+)?(?:e-?\d+)?)(?: (.+))?", cells[1])
        if match is None:
            continue
        value, unit = float(match.group(1)), match.group(2) or "factor"
        if unit != "factor" and unit not in UNITS:
            continue
        for c, cell in zip(controllers, cells[2:]):
            got = re.fullmatch(r"(\d+)/(\d+)", cell)
            if got:
                recovered, trials = int(got.group(1)), int(got.group(2))
                rows.append({"perturbation": cells[0], "value": value, "unit": unit,
                             "controller": c, "trials": trials, "recovered": recovered,
                             "recovered_fraction": recovered / trials})
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="*", type=Path,
                        help="output folders of `ballbot robustness` (each with robustness.json)")
    parser.add_argument("--markdown", type=Path, default=None,
                        help="also the rows of the table in this Markdown file")
    parser.add_argument("--figure", type=Path, default=None,
                        help="draw every row into this PNG")
    args = parser.parse_args()
    rows = []
    for folder in args.folders:
        path = folder / "robustness.json"
        if not path.is_file():
            parser.error(f"{folder} holds no robustness.json (run `ballbot robustness`)")
        rows += json.loads(path.read_text())["rows"]
    if args.markdown is not None:
        have = {(r["controller"], r["perturbation"], r["value"]) for r in rows}
        rows += [r for r in rows_from_markdown(args.markdown.read_text())
                 if (r["controller"], r["perturbation"], r["value"]) not in have]
    if not rows:
        parser.error("no rows: give robustness folders or --markdown")
    order = ["lqr", "compound", "compound_dr", "mpc", "library"]
    controllers = sorted(dict.fromkeys(r["controller"] for r in rows),
                         key=lambda c: (order.index(c) if c in order else len(order), c))
    table = {(r["controller"], r["perturbation"], r["value"]): r for r in rows}
    keys = list(dict.fromkeys((r["perturbation"], r["value"], r["unit"]) for r in rows
                              if r["controller"] == controllers[0]))
    print("| perturbation | value | " + " | ".join(controllers) + " |")
    print("|---|---|" + "---|" * len(controllers))
    for name, value, unit in keys:
        cells = []
        for c in controllers:
            r = table.get((c, name, value))
            cells.append("" if r is None else f"{r['recovered']}/{r['trials']}")
        shown = f"{value:g}" + ("" if unit == "factor" else f" {unit}")
        print(f"| {name} | {shown} | " + " | ".join(cells) + " |")
    print()
    for c in controllers:
        mine = [r["recovered_fraction"] for r in rows if r["controller"] == c]
        keys = [("lqr", r["perturbation"], r["value"]) for r in rows if r["controller"] == c]
        lqr = [table[k]["recovered_fraction"] for k in keys if k in table]
        line = f"{c}: mean recovered fraction {sum(mine) / len(mine):.2f} over {len(mine)} rows"
        if lqr and c != "lqr":
            line += f"; the LQR's on the same rows {sum(lqr) / len(lqr):.2f}"
        print(line)
    if args.figure is not None:
        from ballbot_drake.plots import plot_robustness

        ordered = sorted(rows, key=lambda r: controllers.index(r["controller"]))
        print(f"wrote {plot_robustness(ordered, args.figure)}")


if __name__ == "__main__":
    main()
