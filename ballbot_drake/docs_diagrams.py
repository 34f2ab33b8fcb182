"""Renders the project's real Drake diagrams (``ballbot diagrams``).

Each diagram is built exactly as the code builds it and drawn from
``GetGraphvizString()``; Graphviz's ``dot`` turns that into SVG.
``system_ports`` lists every subsystem's ports from the same objects (the
documentation site's diagram page, ``docs/hooks/diagrams.py``).
"""

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from pydrake.systems.framework import PortDataType

from .control import build_design_model
from .diagram import build_diagram
from .gym_env import build_env_diagram
from .params import Config
from .paths import DEFAULT_POLICY


def diagrams_to_render(config: Config) -> dict:
    """name -> (description, built Diagram)."""
    out = {
        "closed_loop_lqr": ("the 3-D robot under the LQR", build_diagram(config, "lqr")),
        "closed_loop_compound": (
            "the compound controller with the residual as an input port (what the gym "
            "adapter drives)", build_diagram(config, "compound")),
        "closed_loop_mpc": ("the 3-D robot under the constrained MPC (control/mpc.py)",
                            build_diagram(config, "mpc")),
        "closed_loop_library": ("the 3-D robot under the library controller: the bound's "
                                "plans, each tracked by a time-varying LQR "
                                "(controllers/library.py)", build_diagram(config, "library")),
        "lqr_design_model": ("the planar model closed with the speed loop, which Drake "
                             "linearises for the LQR", build_design_model(config)[0]),
    }
    if DEFAULT_POLICY.is_file():
        out["closed_loop_compound_policy"] = (
            "the compound controller with the trained policy inside the diagram",
            build_diagram(config, "compound", policy=DEFAULT_POLICY))
    out["gym_env"] = ("the diagram the gym adapter simulates (with reward and "
                      "termination)", build_env_diagram(config)[0])
    return out


def render_all(config: Config, out_dir: Path,
               diagrams: dict | None = None) -> tuple[list[Path], bool]:
    """Writes NAME.svg for every diagram, or NAME.dot when dot is missing.

    ``diagrams``: the result of ``diagrams_to_render(config)`` if already
    built.  Returns (written paths, True if dot was missing).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dot = shutil.which("dot")
    written = []
    if diagrams is None:
        diagrams = diagrams_to_render(config)
    for name, (_, diagram) in diagrams.items():
        text = diagram.GetGraphvizString(max_depth=1)
        if dot is None:
            path = out_dir / f"{name}.dot"
            path.write_text(text)
        else:
            path = out_dir / f"{name}.svg"
            subprocess.run([dot, "-Tsvg", "-o", str(path)], input=text, text=True, check=True)
        written.append(path)
    return written, dot is None


@dataclass(frozen=True)
class PortInfo:
    """One port of a subsystem: its name, its size (None: abstract-valued),
    and what it is wired to in the diagram: for an input, what feeds it
    ("system.port", or "diagram input NAME"); for an output, what it feeds
    ("system.port" inputs, "diagram output NAME")."""

    name: str
    size: int | None
    wired: tuple[str, ...] = ()


@dataclass(frozen=True)
class SystemPorts:
    name: str
    type_name: str
    inputs: tuple[PortInfo, ...]
    outputs: tuple[PortInfo, ...]


def _type_name(system) -> str:
    # A templated Python system's class is "Name_" + "\U0001d4e3" + "float...": keep Name.
    name = type(system).__name__
    return name.split("_\U0001d4e3")[0]


def _size(port) -> int | None:
    return None if port.get_data_type() == PortDataType.kAbstractValued else port.size()


def system_ports(diagram) -> list[SystemPorts]:
    """Every subsystem of ``diagram`` (one level deep) with its input and
    output ports and their wiring, read from the Diagram object itself."""
    feeds = {}  # (system, input index) -> "source.port"
    consumers = {}  # (system, output index) -> ["destination.port", ...]
    for (dst, i), (src, j) in diagram.connection_map().items():
        feeds[(id(dst), int(i))] = f"{src.get_name()}.{src.get_output_port(int(j)).get_name()}"
        consumers.setdefault((id(src), int(j)), []).append(
            f"{dst.get_name()}.{dst.get_input_port(int(i)).get_name()}")
    exported_in, exported_out = {}, {}
    for k in range(diagram.num_input_ports()):
        for dst, i in diagram.GetInputPortLocators(diagram.get_input_port(k).get_index()):
            exported_in[(id(dst), int(i))] = diagram.get_input_port(k).get_name()
    for k in range(diagram.num_output_ports()):
        src, j = diagram.get_output_port_locator(diagram.get_output_port(k).get_index())
        exported_out.setdefault((id(src), int(j)), []).append(diagram.get_output_port(k).get_name())
    out = []
    for system in diagram.GetSystems():
        inputs = []
        for i in range(system.num_input_ports()):
            port = system.get_input_port(i)
            wired = []
            if (id(system), i) in feeds:
                wired.append(feeds[(id(system), i)])
            if (id(system), i) in exported_in:
                wired.append(f"diagram input {exported_in[(id(system), i)]}")
            inputs.append(PortInfo(port.get_name(), _size(port), tuple(wired)))
        outputs = []
        for j in range(system.num_output_ports()):
            port = system.get_output_port(j)
            wired = sorted(consumers.get((id(system), j), []))
            wired += [f"diagram output {n}" for n in exported_out.get((id(system), j), [])]
            outputs.append(PortInfo(port.get_name(), _size(port), tuple(wired)))
        out.append(SystemPorts(system.get_name(), _type_name(system), tuple(inputs),
                               tuple(outputs)))
    return out
