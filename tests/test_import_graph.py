"""The package's import graph (every import, those inside functions too):
the core imports neither the training package nor the CLI, and no module
reaches itself through imports (tools/import_graph.py reads it)."""

import sys

from ballbot_drake.paths import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "tools"))
import import_graph  # noqa: E402


def test_the_import_graph_keeps_its_rules():
    assert import_graph.violations(REPO_ROOT) == []


def test_the_reader_sees_imports_inside_functions_and_packages(tmp_path):
    """A graph with a core -> training import inside a function, and a circle
    through a package's __init__, is caught (so the rules can fail)."""
    pkg = tmp_path / "ballbot_drake"
    (pkg / "training").mkdir(parents=True)
    (pkg / "control").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "training" / "__init__.py").write_text("")
    (pkg / "training" / "loop.py").write_text("")
    (pkg / "control" / "__init__.py").write_text("from .lqr import x\n")
    (pkg / "control" / "lqr.py").write_text("from ..params import y\nx = 1\n")
    (pkg / "params.py").write_text("from .control.kinematics import z\n")
    (pkg / "control" / "kinematics.py").write_text("z = 1\n")
    (pkg / "policy.py").write_text("def f():\n    from .training.loop import train\n")
    problems = import_graph.violations(tmp_path)
    assert any("ballbot_drake.policy imports ballbot_drake.training.loop" in p
               for p in problems)
    assert any(p.startswith("a circle") and "ballbot_drake.params" in p
               and "ballbot_drake.control" in p for p in problems)
