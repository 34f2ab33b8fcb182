"""The train / evaluate subcommands: bad input gives one clear line and exit code 2."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from ballbot_drake.cli import main
from ballbot_drake.networks import Actor
from ballbot_drake.policy_file import save_policy
from ballbot_drake.training.checkpoints import CHECKPOINT, read_checkpoint
from ballbot_drake.training.run import StopRequest as _StopRequest

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = ROOT / "training" / "configs" / "pendulum.yaml"
TINY = ["--set", "ddpg.hidden_sizes=[16, 16]", "--set", "ddpg.batch_size=16",
        "--set", "ddpg.learning_starts=50", "--set", "ddpg.warmup_steps=50",
        "--eval-episodes", "1", "--no-progress"]


def run_cli(*args, cwd=None):
    """``python -m ballbot_drake.cli ARGS`` in a fresh process."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run([sys.executable, "-m", "ballbot_drake.cli", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=cwd or ROOT,
                          timeout=120)


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.strip()]


def test_unknown_env_id_is_one_line_exit_2_and_writes_nothing(tmp_path):
    out = tmp_path / "runs" / "x"
    proc = run_cli("train", "--config", PENDULUM, "--env", "NoSuchEnv-v3", "--steps", 10,
                   "--out", out)
    assert proc.returncode == 2, proc.stderr
    lines = error_lines(proc.stderr)
    assert len(lines) == 1 and "unknown environment id 'NoSuchEnv-v3'" in lines[0], lines
    assert not (tmp_path / "runs").exists()


def test_train_without_config_picks_the_env_s_default(tmp_path, monkeypatch):
    from ballbot_drake import paths
    from ballbot_drake.cli.train import DEFAULT_ENV, default_config
    from ballbot_drake.training.config import TrainingConfig

    assert default_config("Pendulum-v1")[0] == PENDULUM
    assert default_config("BallbotRecovery-v0")[0] == ROOT / "training" / "configs" / "paper.yaml"
    assert DEFAULT_ENV == TrainingConfig().env_id  # no --env: the paper's config
    path, note = default_config("MountainCarContinuous-v0")
    assert path is None and "TrainingConfig defaults" in note
    # An installed package without training/configs beside it: the defaults, and why.
    monkeypatch.setattr(paths, "CONFIGS_DIR", tmp_path / "configs")
    path, note = default_config("Pendulum-v1")
    assert path is None and "not found" in note
    assert "--config training/configs/pendulum.yaml" in note


def test_train_pendulum_without_config_uses_pendulum_yaml(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--env", "Pendulum-v1", "--steps", "100", "--out", str(out),
                 *TINY]) == 0
    assert f"no --config: {PENDULUM} for 'Pendulum-v1'" in capsys.readouterr().err
    config = json.loads((out / "policy.json").read_text())["config"]
    assert config["env_id"] == "Pendulum-v1"
    assert config["ddpg"]["gamma"] == 0.98 and config["ddpg"]["buffer_size"] == 200000


def test_train_unknown_env_without_config_is_exit_2(tmp_path, capsys):
    out = tmp_path / "runs" / "x"
    assert main(["train", "--env", "NoSuchEnv-v3", "--steps", "10", "--out", str(out)]) == 2
    lines = error_lines(capsys.readouterr().err)
    assert len(lines) == 2, lines  # the note, then the error
    assert "TrainingConfig defaults for 'NoSuchEnv-v3'" in lines[0]
    assert "error: unknown environment id 'NoSuchEnv-v3'" in lines[1]
    assert not (tmp_path / "runs").exists()


def test_train_help_says_what_the_default_config_is(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "300")  # no line breaks inside the names
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])
    assert exit_info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "training/configs/pendulum.yaml for Pendulum-v1" in text
    assert "training/configs/paper.yaml for BallbotRecovery-v0" in text


def test_corrupt_policy_file_is_one_line_exit_2(tmp_path):
    path = tmp_path / "policy.pt"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    proc = run_cli("evaluate", "--env", "Pendulum-v1", "--policy", path, "--episodes", 1)
    assert proc.returncode == 2
    lines = error_lines(proc.stderr)
    assert len(lines) == 1 and "not a readable policy file" in lines[0], lines


def test_resume_without_checkpoint_fails_and_overwrites_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "progress.csv").write_text("precious\n")
    code = main(["train", "--config", str(PENDULUM), "--steps", "100", "--out", str(out),
                 "--resume", *TINY])
    assert code == 2
    assert "no checkpoint to resume from" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["progress.csv"]
    assert (out / "progress.csv").read_text() == "precious\n"


def test_train_resume_and_evaluate_through_the_cli(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--config", str(PENDULUM), "--out", str(out), *TINY]
    assert main([*args, "--steps", "200", "--seed", "1"]) == 0
    # An existing run is not overwritten without --force ...
    assert main([*args, "--steps", "200"]) == 2
    assert "--force" in capsys.readouterr().err
    # ... and --resume without --config takes the checkpoint's configuration.
    assert main(["train", "--out", str(out), "--steps", "300", "--resume",
                 "--no-progress"]) == 0
    assert read_checkpoint(out / CHECKPOINT)["counters"]["step"] == 300
    meta = json.loads((out / "policy.json").read_text())
    assert meta["steps"] == 300 and meta["seed"] == 1 and meta["env_id"] == "Pendulum-v1"
    assert "git_commit" in meta and meta["final_evaluation"]["mean_return"] < 0
    capsys.readouterr()
    assert main(["evaluate", "--policy", str(out / "policy.pt"), "--episodes", "2",
                 "--seed", "5", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["env"] == "Pendulum-v1" and len(report["returns"]) == 2
    assert report["recovered_fraction"] is None and report["nonfinite_episodes"] == 0
    assert report["mean_return"] == np.mean(report["returns"])


@pytest.fixture
def default_sigint():
    """Python's default SIGINT handler, SIGINT unblocked, whatever the test
    process inherited (a shell starts a background job with SIGINT ignored,
    and then a Ctrl-C would be ignored, training would run to its end)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    yield
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    if previous is not None:  # None: set outside Python, cannot be put back
        signal.signal(signal.SIGINT, previous)


def train_with_ctrl_c(monkeypatch, out, at_update=30):
    """``train`` on Pendulum-v1 for 400 steps with a real SIGINT in the middle
    of update number ``at_update`` (so at a step count, not a time); returns
    the exit code and the SIGINT handler in place when the signal was sent."""
    from ballbot_drake.training import ddpg

    calls, seen = {"n": 0}, {}
    update = ddpg.DDPG.update

    def update_then_ctrl_c(self, batch):
        calls["n"] += 1
        if calls["n"] == at_update:  # to this thread: handled before the next step
            seen["handler"] = signal.getsignal(signal.SIGINT)
            signal.raise_signal(signal.SIGINT)
        return update(self, batch)

    monkeypatch.setattr(ddpg.DDPG, "update", update_then_ctrl_c)
    try:
        code = main(["train", "--config", str(PENDULUM), "--out", str(out), "--steps", "400",
                     *TINY])
    finally:
        monkeypatch.setattr(ddpg.DDPG, "update", update)
    assert "handler" in seen, f"only {calls['n']} updates: the SIGINT was never sent"
    return code, seen["handler"]


def assert_stopped_at_update_30(out):
    saved = read_checkpoint(out / CHECKPOINT)
    # The update in hand and its step were finished: one update per step after 50.
    assert saved["counters"]["step"] == 50 + 30
    assert saved["agent"]["n_updates"] == 30 and saved["counters"]["update_credit"] == 0


def is_stop_handler(handler) -> bool:
    return isinstance(getattr(handler, "__self__", None), _StopRequest)


def test_ctrl_c_saves_a_checkpoint_at_a_step_boundary_and_exits_130(
        tmp_path, monkeypatch, default_sigint):
    out = tmp_path / "run"
    code, handler = train_with_ctrl_c(monkeypatch, out)
    assert is_stop_handler(handler), handler
    assert code == 130
    assert_stopped_at_update_30(out)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    assert main(["train", "--out", str(out), "--steps", "400", "--resume",
                 "--no-progress"]) == 0


def test_ctrl_c_checkpoint_works_over_a_program_s_own_sigint_handler(
        tmp_path, monkeypatch, default_sigint):
    """Another SIGINT handler set before training (Ray, a user's program):
    training's takes over for the run and the program's is put back after."""
    calls = []

    def programs_handler(signum, frame):
        calls.append(signum)

    signal.signal(signal.SIGINT, programs_handler)
    out = tmp_path / "run"
    code, handler = train_with_ctrl_c(monkeypatch, out)
    assert is_stop_handler(handler), handler
    assert code == 130
    assert_stopped_at_update_30(out)
    assert signal.getsignal(signal.SIGINT) is programs_handler and calls == []


def test_a_second_ctrl_c_goes_to_the_previous_handler_and_stops_at_once(default_sigint):
    calls = []

    def programs_handler(signum, frame):
        calls.append(signum)

    signal.signal(signal.SIGINT, programs_handler)
    stop = _StopRequest()
    stop.install()
    try:
        signal.raise_signal(signal.SIGINT)  # the first: a request, checked between steps
        assert stop.requested and calls == []
        with pytest.raises(KeyboardInterrupt):
            stop.check()
        with pytest.raises(KeyboardInterrupt):  # the second: at once
            signal.raise_signal(signal.SIGINT)
        assert calls == [signal.SIGINT]
    finally:
        stop.restore()
    assert signal.getsignal(signal.SIGINT) is programs_handler


def test_an_ignored_sigint_stays_ignored(default_sigint):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stop = _StopRequest()
    stop.install()
    signal.raise_signal(signal.SIGINT)
    stop.restore()
    assert not stop.requested and signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def _pendulum_policy(path, obs_dim=3, nan=False):
    actor = Actor(obs_dim, 1, [8, 8], layer_norm=False, obs_clip=None)
    if nan:
        with torch.no_grad():
            for p in actor.parameters():
                p.fill_(float("nan"))
    return save_policy(path, actor, gym.make("Pendulum-v1"), {"note": "test"})


def test_policy_with_wrong_observation_size_is_exit_2(tmp_path, capsys):
    path = _pendulum_policy(tmp_path / "p.pt", obs_dim=5)
    code = main(["evaluate", "--env", "Pendulum-v1", "--policy", str(path), "--episodes", "1"])
    assert code == 2
    lines = error_lines(capsys.readouterr().err)
    assert lines == ["ballbot evaluate: error: policy expects observations of size 5, got 3"]


def test_nan_policy_episodes_are_reported_as_failed_not_a_crash(tmp_path, capsys):
    path = _pendulum_policy(tmp_path / "nan.pt", nan=True)
    code = main(["evaluate", "--env", "Pendulum-v1", "--policy", str(path), "--episodes", "3",
                 "--seed", "0", "--json"])
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["nonfinite_episodes"] == 3 and report["returns"] == [0.0, 0.0, 0.0]
    code = main(["evaluate", "--env", "Pendulum-v1", "--policy", str(path), "--episodes", "2"])
    assert code == 0
    assert "2 episode(s) ended by a non-finite action" in capsys.readouterr().out


SHIPPED = ROOT / "training" / "policies" / "compound_ddpg.pt"


def test_evaluate_refuses_an_environment_in_another_frame(capsys):
    """The shipped policy acts in the canonical wedge; an env in the robot's
    frame would feed it observations it never learned: exit 2, one line."""
    code = main(["evaluate", "--policy", str(SHIPPED), "--episodes", "1",
                 "--env-config", str(ROOT / "examples" / "residual_robot_frame.yaml")])
    assert code == 2
    assert error_lines(capsys.readouterr().err) == [
        "ballbot evaluate: error: the policy acts in the wedge at 120 deg, the environment "
        "in the robot's frame (controller.residual_wedge_deg); give --env-config"]


def test_evaluate_env_config_errors_are_one_line(tmp_path, capsys):
    code = main(["evaluate", "--policy", str(SHIPPED), "--env-config",
                 str(tmp_path / "missing.yaml")])
    assert code == 2
    assert error_lines(capsys.readouterr().err) == [
        f"ballbot evaluate: error: --env-config: no such file: {tmp_path / 'missing.yaml'}"]
    path = _pendulum_policy(tmp_path / "p.pt")
    code = main(["evaluate", "--env", "Pendulum-v1", "--policy", str(path),
                 "--env-config", str(ROOT / "examples" / "residual_wedge.yaml")])
    assert code == 2
    assert error_lines(capsys.readouterr().err) == [
        "ballbot evaluate: error: --env-config is for the Ballbot environments, not "
        "'Pendulum-v1'"]
