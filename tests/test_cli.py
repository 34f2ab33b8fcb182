"""The ``ballbot`` command: outputs of simulate, and one-line errors."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from ballbot_drake.cli import main


def run_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "ballbot_drake", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_simulate_json_and_files(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("simulate", "--controller", "lqr", "--alpha", "210", "--beta", "7.5",
                   "--duration", "2", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert len(lines) == 1
    result = json.loads(lines[0])
    for key in ("controller", "alpha_deg", "beta_deg", "duration_s", "recovered", "fell",
                "max_tilt_deg", "final_tilt_deg", "wall_s", "real_time_factor"):
        assert key in result
    assert result["recovered"] is True and result["fell"] is False
    assert (out / "recovery.png").stat().st_size > 10_000
    html = (out / "replay.html").read_text()
    # Self-contained: the viewer, the scene and the animation are embedded
    # (as data: URLs the page feeds to the viewer); nothing is loaded.
    assert "<html" in html.lower() and len(html) > 100_000
    assert html.count("handle_command_bytearray") > 20
    assert 'src="http' not in html and "src='http" not in html
    assert json.loads((out / "result.json").read_text())["beta_deg"] == 7.5


def exit_code(args) -> int:
    try:
        return main(args)
    except SystemExit as stop:  # argparse's own refusals
        return stop.code


@pytest.mark.parametrize("args, needle", [
    (["simulate", "--beta", "-1"], "beta"),
    (["simulate", "--beta", "nan"], "beta"),
    (["simulate", "--beta", "61"], "beta"),
    (["simulate", "--beta", "5", "--controller", "pid"], "controller"),
    (["simulate", "--beta", "5", "--config", "missing.yaml"], "not found"),
    (["simulate", "--beta", "5", "--duration", "0"], "duration"),
    (["simulate", "--beta", "5", "--bogus"],
     "ballbot simulate: error: unrecognized arguments: --bogus"),
    (["simulate", "--beta", "5", "--controller", "lqr", "--policy", "x.pt"], "policy"),
    (["frobnicate"], "frobnicate"),
    (["recovery-map", "--out", "x", "--beta-step", "0"], "beta-step"),
    (["recovery-map", "--out", "x", "--beta-step", "-2"], "beta-step"),
    (["recovery-map", "--out", "x", "--beta-max", "61"], "beta-max"),
    (["recovery-map", "--out", "x", "--controller", "compound", "--policy", "missing.pt"],
     "not found"),
    (["recovery-map", "--out", "x", "--policy", "x.pt"], "only used with --controller compound"),
    (["recovery-map", "--out", "x", "--workers", "0"], "workers"),
    (["recovery-map", "--out", "x", "--backend", "ray", "--ray-address", "127.0.0.1:1"],
     "cannot reach"),
    (["recovery-map", "--out", "x", "--ray-address", "127.0.0.1:1"], "--backend ray"),
    (["compare", "--out", "x", "--policy", "missing.pt"], "not found"),
    (["recovery-map", "--out", "x", "--symmetry", "--alpha-step", "45"], "alpha-step 45"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle, capsys):
    assert exit_code(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert needle in err and "Traceback" not in err


def test_unknown_config_field_is_named(tmp_path, capsys):
    path = tmp_path / "c.yaml"
    path.write_text("robot:\n  ball_mas: 3\n")
    assert main(["simulate", "--beta", "5", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "robot.ball_mas" in err and len(err.splitlines()) == 1


def test_cli_exits_nonzero_as_a_process():
    proc = run_cli("simulate", "--beta", "70")
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "beta" in proc.stderr


def test_demo_end_to_end_on_a_tiny_grid(tmp_path):
    """The main job on 6 directions x 1 tilt, 1 s episodes: by the robot's
    symmetry (its default) one direction is run per map, the rest are its
    images; every file the demo promises is written."""
    out = tmp_path / "demo"
    proc = run_cli("demo", "--alpha-step", "60", "--beta-max", "6", "--beta-step", "6",
                   "--duration", "1", "--workers", "1", "--no-progress", "--out", str(out),
                   "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    for name in ("lqr", "compound", "mpc"):
        m = summary["maps"][name]
        assert m["cells"] == 6 and m["cells_computed"] == 1 and m["symmetry"] is True
        assert (out / f"replay_{name}.html").stat().st_size > 100_000
        assert (out / f"recovery_{name}.png").is_file()
    for name in ("lqr_free", "library"):
        m = summary["maps"][name]
        assert m["cells"] == 6 and m["cells_computed"] == 1 and m["symmetry"] is True
        assert summary[f"{name}_area_ratio"] is not None
    for png in ("comparison.png", "comparison_lqr_free.png", "comparison_mpc.png",
                "comparison_library.png", "time_figures.png"):
        assert (out / png).stat().st_size > 10_000


def test_output_cut_short_by_its_reader_is_not_a_traceback():
    """`ballbot design | true`: the reader has left, the command exits quietly."""
    proc = subprocess.run(f"{sys.executable} -m ballbot_drake design | true", shell=True,
                          capture_output=True, text=True, timeout=300)
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr


def test_design_json():
    proc = run_cli("design", "--json")
    assert proc.returncode == 0, proc.stderr
    design = json.loads(proc.stdout)
    assert len(design["K"][0]) == 4 and all(p[0] < 0 for p in design["closed_loop_poles"])


# --- the import graph ---------------------------------------------------------------

PACKAGE = Path(__file__).resolve().parents[1] / "ballbot_drake"
CORE = ("params", "model", "sdf", "control", "estimator", "planar", "diagram", "recovery",
        "maps", "cells", "gym_env", "policy")


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (anywhere in it, lazy
    imports in functions included), from each file's syntax tree.  ``from A
    import B`` counts as importing A and, where B is a module, A.B; the
    parent packages Python imports on the way are not counted."""
    files = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        files[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    graph = {}
    for name, (path, is_package) in files.items():
        package = name if is_package else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.split(".")[:len(package.split(".")) - node.level + 1]
                    base = ".".join(parent + ([node.module] if node.module else []))
                targets.add(base)
                targets.update(f"{base}.{alias.name}" for alias in node.names)
        graph[name] = {t for t in targets if t in files and t != name}
    return graph


def is_cli(module: str) -> bool:
    return (module in ("ballbot_drake.cli", "ballbot_drake.__main__")
            or module.startswith("ballbot_drake.cli."))


def is_core(module: str) -> bool:
    return any(module == f"ballbot_drake.{c}" or module.startswith(f"ballbot_drake.{c}.")
               for c in CORE)


def reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for target in graph[todo.pop()] - seen:
            seen.add(target)
            todo.append(target)
    return seen


def test_the_command_line_modules_import_no_circle_and_the_core_no_cli():
    graph = import_graph()
    cli = sorted(m for m in graph if is_cli(m))
    assert "ballbot_drake.cli.common" in cli and "ballbot_drake.cli.train" in cli
    circles = [m for m in cli if m in reachable({k: v & set(cli) for k, v in graph.items()}, m)]
    assert not circles, f"command-line modules in an import circle: {circles}"
    core = sorted(m for m in graph if is_core(m))
    assert "ballbot_drake.maps" in core and "ballbot_drake.control.lqr" in core
    bad = {m: sorted(t for t in reachable(graph, m) if is_cli(t)) for m in core}
    assert not {m: t for m, t in bad.items() if t}, "the core imports the CLI"
    # Each command module imports the shared helpers and the library, no other command.
    for m in cli:
        if m.startswith("ballbot_drake.cli.") and m != "ballbot_drake.cli.common":
            assert graph[m] & set(cli) <= {"ballbot_drake.cli", "ballbot_drake.cli.common"}, m
