"""Controllers are components: one defined here alone, registered, is built
into the diagram, run by EpisodeRunner, mapped by run_map, run by
robustness and offered by the CLI, with no edit anywhere else."""

import json
from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.systems.framework import BasicVector, LeafSystem

from ballbot_drake import controllers
from ballbot_drake.cli import main
from ballbot_drake.controllers import Controller, ControllerError, ControllerPorts, register
from ballbot_drake.maps import Grid, make_spec, run_map
from ballbot_drake.recovery import EpisodeInputError, EpisodeRunner
from ballbot_drake.robustness import run_perturbation


class TiltPD(LeafSystem):
    """u = kp * tilt + kd * tilt_rate + kv * ball_rate per plane (rad/s),
    as examples/custom_controller.py."""

    def __init__(self, kp, kd, kv):
        super().__init__()
        self.gains = (kp, kd, kv)
        self.DeclareVectorInputPort("planar_state", 8)
        self.DeclareVectorOutputPort("virtual_wheel_target", BasicVector(3), self._calc)

    def _calc(self, context, output):
        x = self.get_input_port(0).Eval(context)
        kp, kd, kv = self.gains
        u = [kp * (th + ph) + kd * (thd + phd) + kv * thd
             for th, ph, thd, phd in (x[0:4], x[4:8])]
        output.SetFromVector([u[0], u[1], 0.0])


@register
@dataclass
class ToyPD(Controller):
    """A hand-tuned PD law on the tilt, counting its episodes."""

    name = "toy_pd"
    label = "toy PD"
    summary = "a PD law defined in a test"
    kp: float = 260.0
    kd: float = 60.0
    kv: float = 10.0

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        pd = builder.AddNamedSystem("toy_pd", TiltPD(self.kp, self.kd, self.kv))
        builder.Connect(sensed.planar_state, pd.get_input_port(0))
        return ControllerPorts(pd.get_output_port(0), systems={"pd": pd, "episodes": [0]})

    def reset(self, ports) -> None:
        ports.systems["episodes"][0] += 1

    def stats(self, ports) -> dict:
        return {"episodes": ports.systems["episodes"][0]}


def test_registry_knows_the_toy_and_the_built_in_ones():
    assert {"passive", "lqr", "compound", "mpc", "external", "tracker"} <= set(controllers.names())
    assert "toy_pd" in controllers.names(cli=True)
    assert "tracker" not in controllers.names(cli=True)
    assert controllers.label("toy_pd") == "toy PD"
    with pytest.raises(ControllerError, match="unknown controller 'nope'"):
        controllers.get("nope")
    with pytest.raises(ControllerError, match="only used by the compound"):
        controllers.make("toy_pd", policy="x.pt")


def test_episode_runner_runs_the_toy_by_name_and_as_an_instance(config):
    runner = EpisodeRunner(config, "toy_pd", log=False)
    first = runner.run(30.0, 5.0, 2.0)
    assert first.controller == "toy_pd" and first.recovered, first.summary()
    again = runner.run(30.0, 5.0, 2.0)
    assert again.controller_stats == {"episodes": 2}  # its reset ran before each episode
    assert again.final_tilt_deg == first.final_tilt_deg  # deterministic
    weak = EpisodeRunner(config, ToyPD(kp=20.0, kd=1.0, kv=0.0), log=False).run(30.0, 5.0, 2.0)
    assert weak.fell  # the options reach the diagram
    with pytest.raises(EpisodeInputError, match="unknown controller"):
        EpisodeRunner(config, "nope")


def test_run_map_and_robustness_take_the_toy(config, tmp_path):
    spec = make_spec(config, "toy_pd", Grid(120.0, 6.0, 3.0), 1.5)
    result = run_map(config, spec, tmp_path / "map", workers=1, progress=False)
    summary = json.loads((tmp_path / "map" / "summary.json").read_text())
    assert summary["controller"] == "toy_pd" and summary["cells"] == 6
    assert result.recovered_grid()[:, 0].all()  # 3 deg recovers in every direction
    rows = run_perturbation(config, "toy_pd", None, "push", [0.0], tmp_path / "robust",
                            workers=1, progress=False)
    assert rows[0]["controller"] == "toy_pd" and rows[0]["trials"] == 5
    assert rows[0]["recovered"] == 5  # at rest, no push: it stays up


def test_the_cli_offers_the_toy(tmp_path, capsys):
    assert main(["simulate", "--controller", "toy_pd", "--alpha", "90", "--beta", "4",
                 "--duration", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["controller"] == "toy_pd" and result["recovered"] is True
    assert np.isfinite(result["final_tilt_deg"])


def test_a_controller_with_options_runs_on_worker_processes(config, tmp_path):
    """Given as an instance, the controller is pickled to the spawned workers,
    which import this file to rebuild it: the same rows as in-process."""
    weak = ToyPD(kp=200.0, kd=40.0)
    grid = Grid(180.0, 8.0, 4.0)
    one = run_map(config, make_spec(config, weak, grid, 1.0), tmp_path / "one", workers=1,
                  progress=False)
    two = run_map(config, make_spec(config, weak, grid, 1.0), tmp_path / "two", workers=2,
                  progress=False)
    assert [c.final_tilt_deg for c in one.cells] == [c.final_tilt_deg for c in two.cells]
    assert one.spec.manifest()["controller"] == "toy_pd"
