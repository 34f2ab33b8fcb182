"""What a balance controller is, and the registry the package reads them from.

A controller is a small dataclass (its options, such as a policy file) that
adds its systems to a ``DiagramBuilder`` between the sensed signals and the
motors' targets, in the spirit of Drake's ``hardware_sim`` drivers::

    sensed (planar_state, observation, wheel_speed)
        --> [ controller.add_to(builder, config, sensed) ] --> virtual-wheel targets
        --> omniwheel kinematics --> motor drives --> plant          (diagram.py)

``add_to`` returns ``ControllerPorts``: the output of virtual-wheel target
speeds [sagittal, coronal, yaw] in rad/s (None: the drives stay off), the
input ports the diagram exports (the gym adapter's "residual"), and the
systems the controller's per-episode hooks use.  Everything that knows about
one controller lives in its module (``controllers/lqr.py``, ``compound.py``,
...): its name, its label on plots, whether it takes a policy, its part of
the closed loop's symmetry, its reset at an episode's start and what it
reports after one.

``@register`` puts a controller class in the registry under its ``name``;
the diagram, ``EpisodeRunner``, the maps, robustness, the CLI's choices and
the plots read it from there (``get``, ``names``, ``make``, ``label``), so a
new controller is one new module.
"""

from dataclasses import dataclass, field
from typing import ClassVar


class ControllerError(ValueError):
    """An unknown controller name, or options it does not take."""


@dataclass
class Sensed:
    """The signals a controller may read (output ports): the estimator's
    ``planar_state`` (8: per plane theta, phi, theta', phi') and
    ``observation`` (7), and the measured hub speeds ``wheel_speed`` (3),
    each through the robot's sensor noise when it has any (``robot/``)."""

    planar_state: object
    observation: object
    wheel_speed: object

    def port(self, name: str):
        return getattr(self, name)


@dataclass
class ControllerPorts:
    """What ``Controller.add_to`` added.

    ``virtual_target``: output port of the virtual-wheel target speeds
    [sagittal, coronal, yaw] (rad/s), or an input port (3) that something
    outside connects later (the "external" controller), or None: drives off.
    ``inputs``: input ports to export by name.  ``systems``: the systems the
    controller's ``reset``, ``failure`` and ``stats`` read, by name.
    """

    virtual_target: object | None
    inputs: dict = field(default_factory=dict)
    systems: dict = field(default_factory=dict)


class Controller:
    """Base class of the controllers (subclasses are dataclasses of options).

    Class attributes: ``name`` (the registry key and the CLI's choice),
    ``label`` (plots), ``summary`` (``--help``), ``takes_policy`` (whether
    ``policy=`` is an option), ``needs_policy`` (episodes need a policy),
    ``cli`` (offered as a ``--controller`` choice; False for controllers
    built from data a command does not take, such as the bound's tracker),
    and ``settled_stop(config)`` below.
    """

    name: ClassVar[str] = ""
    label: ClassVar[str] = ""
    summary: ClassVar[str] = ""  # a few words for the commands' --help
    takes_policy: ClassVar[bool] = False
    needs_policy: ClassVar[bool] = False
    cli: ClassVar[bool] = True

    def add_to(self, builder, config, sensed: Sensed) -> ControllerPorts:
        raise NotImplementedError

    # --- the episode runner's hooks (EpisodeRunner) ------------------------------
    def episode_refusal(self) -> str | None:
        """Why episodes cannot run with this controller as it is (None: they
        can), such as a policy it needs and was not given."""
        if self.needs_policy and getattr(self, "policy", None) is None:
            return f"the {self.name} controller needs a policy"
        return None

    def connect(self, builder, handles) -> None:
        """Called once the robot and the controller are in ``builder``
        (``diagram.BallbotHandles``): for systems wired from outside."""

    def settled_stop(self, config) -> bool:
        """Whether a map's recovered episode may end once the state is in the
        LQR's certified region (``settled.py``): True where this controller is
        the LQR about the origin there."""
        return True

    def reset(self, ports: ControllerPorts) -> None:
        """Called before every episode: clear what the controller keeps
        between episodes outside the diagram's context."""

    def failure(self, ports: ControllerPorts) -> str | None:
        """After an episode: why the controller stopped the simulation (a
        fall reason such as "policy_nan"), or None."""
        return None

    def stats(self, ports: ControllerPorts) -> dict | None:
        """After an episode: the controller's own figures (the MPC's solve
        times), or None."""
        return None

    def symmetry_refusal(self, config) -> str | None:
        """Why this controller need not have the robot's three-fold and
        mirror symmetry on ``config`` (None: it has it when the plant does)."""
        return None

    @property
    def policy_path(self) -> str | None:
        """The policy file it runs (controllers that take one), else None."""
        return None


_REGISTRY: dict[str, type[Controller]] = {}


def register(cls: type[Controller]) -> type[Controller]:
    """Class decorator: adds ``cls`` to the registry under ``cls.name``."""
    if not cls.name:
        raise ControllerError(f"{cls.__name__} has no name")
    known = _REGISTRY.get(cls.name)
    if known is not None and known is not cls and known.__qualname__ != cls.__qualname__:
        raise ControllerError(f"a controller named {cls.name!r} is registered already "
                              f"({known.__module__}.{known.__qualname__})")
    _REGISTRY[cls.name] = cls
    return cls


def names(cli: bool | None = None) -> tuple[str, ...]:
    """The registered names (``cli=True``: those the commands offer)."""
    return tuple(n for n, c in _REGISTRY.items() if cli is None or c.cli == cli)


def get(name: str) -> type[Controller]:
    if name not in _REGISTRY:
        raise ControllerError(f"unknown controller {name!r}: choose one of "
                              f"{', '.join(names())}")
    return _REGISTRY[name]


def make(controller: "str | Controller", policy=None) -> Controller:
    """A controller from its name (and ``policy`` for those that take one),
    or ``controller`` itself when it is one already."""
    if isinstance(controller, Controller):
        if policy is not None:
            raise ControllerError("pass the policy to the controller itself, not beside it")
        return controller
    if not isinstance(controller, str):
        raise ControllerError(f"a controller is a name or a Controller, got {controller!r}")
    cls = get(controller)
    if policy is not None:
        if not cls.takes_policy:
            with_policy = [n for n, c in _REGISTRY.items() if c.takes_policy]
            raise ControllerError(f"a policy is only used by the {' or '.join(with_policy)} "
                                  "controller")
        return cls(policy=policy)
    return cls()


def label(name: str) -> str:
    """The controller's label on plots (its name when it is not registered)."""
    cls = _REGISTRY.get(name)
    return cls.label if cls is not None and cls.label else name
