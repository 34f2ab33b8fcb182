"""The typed configuration: defaults, YAML overrides, refusals that name the field."""

import math

import pytest

from ballbot_drake.params import Config, ConfigError, dump_config, load_config


def write(tmp_path, text):
    path = tmp_path / "cfg.yaml"
    path.write_text(text)
    return path


def test_defaults_are_valid_and_round_trip(tmp_path):
    config = load_config()
    assert config == Config()
    again = load_config(write(tmp_path, dump_config(config)))
    assert again == config


def test_override_changes_only_that_field(tmp_path):
    config = load_config(write(tmp_path, "motor:\n  current_limit: 3.0\n"))
    assert config.motor.current_limit == 3.0
    assert config.robot == Config().robot


def test_derived_motor_figures():
    m = Config().motor
    # maxon EC 45 flat 50 W: 6250 rpm through 15:1 is 43.6 rad/s at the wheel.
    assert m.no_load_speed == pytest.approx(6250 * 2 * math.pi / 60 / 15)
    assert m.current_torque_limit == pytest.approx(0.036 * 4.0 * 15 * 0.81)


@pytest.mark.parametrize("text, field", [
    ("robot:\n  ball_mas: 3\n", "robot.ball_mas"),
    ("robot:\n  ball_mass: heavy\n", "robot.ball_mass"),
    ("robot:\n  ball_mass: -1\n", "robot.ball_mass"),
    ("robot:\n  ball_radius: 0\n", "robot.ball_radius"),
    ("robot:\n  rollers_per_row: 5.5\n", "robot.rollers_per_row"),
    ("contact:\n  time_step: 0.003\n", "controller.period"),
    ("contact:\n  discrete_contact_approximation: magic\n",
     "contact.discrete_contact_approximation"),
    ("motor:\n  gear_efficiency: 1.5\n", "motor.gear_efficiency"),
    ("episode:\n  fall_angle_deg: .nan\n", "episode.fall_angle_deg"),
    ("controller:\n  q_diag: [1, 2, 3]\n", "controller.q_diag"),
    ("gym:\n  eval_alphas_deg: [0, .nan]\n", "gym.eval_alphas_deg"),
    ("bogus:\n  x: 1\n", "bogus"),
])
def test_bad_values_are_refused_naming_the_field(tmp_path, text, field):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert field in str(err.value)
    assert str(err.value).startswith(f"{path}: "), "and the file"


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError):
        load_config(write(tmp_path, "robot: [1, 2\n"))
    with pytest.raises(ConfigError, match="mapping"):
        load_config(write(tmp_path, "robot: 3\n"))
