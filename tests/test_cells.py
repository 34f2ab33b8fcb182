"""The resumable cell runner: one rule for a cut last line, a folder of
another run refused, the same rows on any worker count; and robustness
resuming through it."""

import json

import pytest

from ballbot_drake.cells import (
    CELLS_JSONL,
    MANIFEST,
    CellsError,
    CellTask,
    read_done,
    run_cells,
    run_resumable,
)

# A task with no episodes in it: the row of cell (a, b) is a * scale + b.
_STATE = {}


def _init(scale: float, one_thread: bool) -> None:
    _STATE.update(scale=scale, one_thread=one_thread)


def _run(args: tuple) -> dict:
    a, b, offset = args
    return {"a": a, "b": b, "value": a * _STATE["scale"] + b + offset,
            "one_thread": _STATE["one_thread"]}


def _key(row: dict) -> tuple:
    return row["a"], row["b"]


TASK = CellTask(_init, (10.0,), _run, _key)
CELLS = [(1.0, 1.0), (1.0, 2.0), (2.0, 1.0), (2.0, 2.0)]
MANIFEST_A = {"what": "toy", "scale": 10.0}


def _run_toy(folder, manifest=MANIFEST_A, **kwargs):
    computed = []
    run = run_resumable(folder, manifest, CELLS, TASK, cell_args=(0.5,), progress=False,
                        on_cell=lambda row: computed.append(_key(row)), **kwargs)
    return run, computed


def test_a_cut_last_line_is_dropped_its_cell_reruns_and_the_next_row_starts_a_line(tmp_path):
    full, _ = _run_toy(tmp_path / "full", workers=1)
    assert full.computed == 4 and full.workers == 1
    assert full.rows[(2.0, 1.0)]["value"] == 21.5
    assert full.rows[(1.0, 1.0)]["one_thread"] is False  # in the caller's process
    lines = (tmp_path / "full" / CELLS_JSONL).read_text().splitlines()
    # A run killed while writing its third row.
    folder = tmp_path / "cut"
    folder.mkdir()
    (folder / MANIFEST).write_text(json.dumps(MANIFEST_A))
    (folder / CELLS_JSONL).write_text("\n".join(lines[:2]) + "\n" + lines[2][:15])
    assert set(read_done(folder, MANIFEST_A, _key)) == set(CELLS[:2])
    resumed, computed = _run_toy(folder, workers=1)
    assert computed == CELLS[2:] and resumed.computed == 2
    assert resumed.rows == full.rows
    text = (folder / CELLS_JSONL).read_text()
    assert text.splitlines()[2] == lines[2][:15]  # the cut line stays, on its own line
    assert text.endswith("\n") and len(text.splitlines()) == 5
    # Nothing left to run: nothing computed, nothing appended.
    again, computed = _run_toy(folder, workers=1)
    assert again.computed == 0 and not computed and again.rows == full.rows
    assert (folder / CELLS_JSONL).read_text() == text


def test_a_folder_of_another_run_is_refused_and_left_alone(tmp_path):
    _run_toy(tmp_path, workers=1)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(CellsError, match="holds a different sweep .differs in scale"):
        _run_toy(tmp_path, manifest=MANIFEST_A | {"scale": 3.0}, workers=1)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_a_process_pool_gives_the_same_rows(tmp_path):
    one, _ = _run_toy(tmp_path / "one", workers=1)
    two, computed = _run_toy(tmp_path / "two", workers=2)
    assert sorted(computed) == CELLS and two.workers == 2
    assert {k: r["value"] for k, r in two.rows.items()} == \
        {k: r["value"] for k, r in one.rows.items()}
    assert all(r["one_thread"] for r in two.rows.values())  # worker processes keep to one core
    rows = []
    run_cells(TASK, [c + (0.0,) for c in CELLS], rows.append, workers=2)
    assert sorted(r["value"] for r in rows) == [11.0, 12.0, 21.0, 22.0]


@pytest.mark.parametrize("kwargs, needle", [
    ({"backend": "slurm"}, "unknown backend"),
    ({"workers": 0}, "workers must be a positive integer"),
    ({"ray_address": "head:1"}, "needs --backend ray"),
])
def test_bad_backends_are_refused_before_anything_is_written(tmp_path, kwargs, needle):
    with pytest.raises(CellsError, match=needle):
        _run_toy(tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


def test_robustness_resumes_through_the_same_rule(config, tmp_path):
    from ballbot_drake.robustness import run_perturbation

    def run():
        return run_perturbation(config, "lqr", None, "push", [6.0], tmp_path, workers=1,
                                progress=False)

    rows = run()
    path = tmp_path / "lqr" / "push" / "6" / CELLS_JSONL
    text = path.read_text()
    assert len(text.splitlines()) == 5
    assert run() == rows and path.read_text() == text  # resumed: nothing appended
    lines = text.splitlines()
    path.write_text("\n".join(lines[:4]) + "\n" + lines[4][:30])  # the last row cut
    assert run() == rows
    resumed = path.read_text().splitlines()
    assert resumed[:4] == lines[:4] and resumed[4] == lines[4][:30]
    assert [json.loads(x) for x in resumed[5:]] == [json.loads(lines[4])]
