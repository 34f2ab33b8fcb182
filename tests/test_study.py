"""`ballbot study`: runs of algorithms x seeds as tasks, resumable run by run."""

import json
from pathlib import Path

import pytest

from ballbot_drake.training.study import make_spec, read_progress, run_study

CONFIGS = Path(__file__).resolve().parents[1] / "training" / "configs"


def small() -> dict:
    """Pendulum (200-step episodes), small networks, an evaluation and a
    checkpoint every 200 steps, for both algorithms."""
    out = {"train.eval_every": 200, "train.eval_episodes": 1, "train.checkpoint_every": 200}
    for alg in ("ddpg", "td3"):
        out.update({f"{alg}.hidden_sizes": [16, 16], f"{alg}.batch_size": 16,
                    f"{alg}.buffer_size": 1000, f"{alg}.learning_starts": 50})
    out["td3.warmup_steps"] = 50
    return out


def test_a_study_runs_skips_what_is_done_and_continues_to_more_steps(tmp_path):
    spec = make_spec(CONFIGS / "pendulum.yaml", small(), ["ddpg", "td3"], [3], 400)
    rows = run_study(spec, tmp_path, workers=1, progress=False)
    assert [r["run"] for r in rows] == ["ddpg_s3", "td3_s3"]
    assert all(r["trained_steps"] == 400 and not r["resumed"] for r in rows)
    assert [r["step"] for r in read_progress(tmp_path / "td3_s3")] == [0, 200, 400]
    assert (tmp_path / "study.png").stat().st_size > 5_000
    assert json.loads((tmp_path / "study.json").read_text()) == rows

    # The same study again: nothing runs (the checkpoints are not touched).
    stamp = (tmp_path / "ddpg_s3" / "checkpoint.pt").stat().st_mtime_ns
    assert run_study(spec, tmp_path, workers=1, progress=False) == rows
    assert (tmp_path / "ddpg_s3" / "checkpoint.pt").stat().st_mtime_ns == stamp

    # A run trained to its steps whose row was lost (killed before it was
    # recorded): its row is read back, nothing trains.
    (tmp_path / "cells.jsonl").unlink()
    again = run_study(spec, tmp_path, workers=1, progress=False)
    assert [r["trained_steps"] for r in again] == [400, 400]
    assert (tmp_path / "ddpg_s3" / "checkpoint.pt").stat().st_mtime_ns == stamp

    # More steps: every run continues from its checkpoint, its curve too.
    longer = make_spec(CONFIGS / "pendulum.yaml", small(), ["ddpg", "td3"], [3], 600)
    rows = run_study(longer, tmp_path, workers=1, progress=False)
    assert all(r["trained_steps"] == 600 and r["resumed"] for r in rows)
    assert [r["step"] for r in read_progress(tmp_path / "ddpg_s3")] == [0, 200, 400, 600]


def test_another_config_in_the_same_folder_is_refused(tmp_path):
    from ballbot_drake.cells import CellsError

    spec = make_spec(CONFIGS / "pendulum.yaml", small(), ["ddpg"], [1], 200)
    run_study(spec, tmp_path, workers=1, progress=False)
    other = make_spec(CONFIGS / "pendulum.yaml", {**small(), "ddpg.gamma": 0.9}, ["ddpg"],
                      [1], 200)
    with pytest.raises(CellsError, match="different sweep"):
        run_study(other, tmp_path, workers=1, progress=False)


@pytest.mark.parametrize("args, message", [
    (["--algorithms", "ppo"], "algorithm"),
    (["--set", "train.env_workers=2"], "one process"),
    (["--steps", "0"], "positive"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message, capsys):
    from ballbot_drake.cli import main

    base = ["--config", str(CONFIGS / "pendulum.yaml"), "--steps", "200",
            "--out", str(tmp_path / "s")]
    assert main(["study", *base, *args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert not (tmp_path / "s").exists()  # nothing written



def test_the_command_runs_a_study_and_its_workers_are_runs_at_once(tmp_path, capsys):
    """--workers is how many runs go at once, not the runs' env workers."""
    from ballbot_drake.cli import main

    sets = [f"--set={k}={json.dumps(v)}" for k, v in small().items()]
    out = tmp_path / "s"
    assert main(["study", "--config", str(CONFIGS / "pendulum.yaml"), "--algorithms", "ddpg",
                 "--seeds", "4", "--steps", "200", "--workers", "1", "--no-progress",
                 "--out", str(out), *sets]) == 0
    manifest = json.loads((out / "sweep.json").read_text())
    assert all(not k.startswith("train.env_workers") for k, _ in manifest["overrides"])
    assert "ddpg_s4" in capsys.readouterr().out
    assert json.loads((out / "study.json").read_text())[0]["trained_steps"] == 200
