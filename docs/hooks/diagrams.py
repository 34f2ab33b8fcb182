"""mkdocs hook: the diagram page, rendered from the real Drake Diagrams.

At every build (``make docs``, ``mkdocs build`` or ``mkdocs serve``):

- ``on_config`` checks that Graphviz's ``dot`` is installed, and stops the
  build with what to install if it is not;
- ``on_files`` builds every diagram the project builds
  (``ballbot_drake.docs_diagrams.diagrams_to_render``, what ``ballbot
  diagrams`` renders), renders each to ``build/docs/diagrams/NAME.svg`` with
  the same ``render_all``, and adds those files to the site as
  ``diagrams/NAME.svg``;
- ``on_page_markdown`` replaces the line ``<!-- diagrams -->`` of
  ``diagrams.md`` with one section per diagram: its SVG, and a table of its
  subsystems with their input and output ports, sizes and wiring, read from
  the Diagram objects (``docs_diagrams.system_ports``).
"""

import shutil
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

MARKER = "<!-- diagrams -->"
PAGE = "diagrams.md"
_sections: list[str] = []


def on_config(config):
    if shutil.which("dot") is None:
        raise PluginError(
            "The diagram page needs Graphviz's dot to render the Drake diagrams to SVG, "
            "and it is not on PATH. Install Graphviz (Debian/Ubuntu: "
            "sudo apt-get install graphviz; macOS: brew install graphviz) and build again.")
    return config


def on_files(files, config):
    from ballbot_drake.docs_diagrams import diagrams_to_render, render_all, system_ports
    from ballbot_drake.params import load_config

    out_dir = Path(config.config_file_path).resolve().parent / "build" / "docs" / "diagrams"
    if out_dir.is_dir():
        shutil.rmtree(out_dir)
    params = load_config()
    diagrams = diagrams_to_render(params)
    written, missing_dot = render_all(params, out_dir, diagrams)
    if missing_dot:  # on_config checked; dot vanished meanwhile
        raise PluginError("Graphviz's dot was not found: install graphviz")
    _sections.clear()
    for path in written:
        files.append(File.generated(config, f"diagrams/{path.name}", abs_src_path=str(path)))
    _sections.append(_contents((name, d) for name, (d, _) in diagrams.items()))
    for name, (description, diagram) in diagrams.items():
        _sections.append(_section(name, description, diagram, system_ports(diagram)))
    return files


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri != PAGE:
        return markdown
    if MARKER not in markdown:
        raise PluginError(f"{PAGE} lacks the line {MARKER} where the diagrams go")
    return markdown.replace(MARKER, "\n\n".join(_sections))


def _port(port, arrow: str) -> str:
    size = "abstract" if port.size is None else str(port.size)
    text = f"`{port.name}` ({size})"
    if port.wired:
        text += f" {arrow} " + ", ".join(
            f"exported as `{w.split()[-1]}`" if w.startswith("diagram ") else f"`{w}`"
            for w in port.wired)
    return text


def _ports(ports, arrow: str) -> str:
    wired = [_port(p, arrow) for p in ports if p.wired]
    free = [_port(p, arrow) for p in ports if not p.wired]
    if free and wired:
        wired.append(f"<small>not wired: {', '.join(free)}</small>")
    elif free:
        wired = free
    return "<br>".join(wired) if wired else "&mdash;"


def _exported(ports) -> str:
    from pydrake.systems.framework import PortDataType

    def size(port):
        abstract = port.get_data_type() == PortDataType.kAbstractValued
        return "abstract" if abstract else str(port.size())

    return ", ".join(f"`{p.get_name()}` ({size(p)})" for p in ports) or "none"


def _contents(names_descriptions) -> str:
    return "\n".join(f"- [{name}](#{name}): {description}"
                     for name, description in names_descriptions)


def _section(name, description, diagram, systems) -> str:
    inputs = [diagram.get_input_port(i) for i in range(diagram.num_input_ports())]
    outputs = [diagram.get_output_port(i) for i in range(diagram.num_output_ports())]
    rows = [
        f"| `{s.name}` | {s.type_name} | {_ports(s.inputs, '&larr;')} "
        f"| {_ports(s.outputs, '&rarr;')} |"
        for s in systems
    ]
    return "\n".join([
        f"## {name}",
        "",
        f"{description[0].upper()}{description[1:]}: the Diagram `{diagram.get_name()}`, "
        f"{len(systems)} subsystems. Click the picture for the full-size SVG.",
        "",
        f"[![{name}](diagrams/{name}.svg)](diagrams/{name}.svg)",
        "",
        f"**Exported inputs:** {_exported(inputs)}.  ",
        f"**Exported outputs:** {_exported(outputs)}.",
        "",
        '<div class="ports" markdown>',
        "",
        "| system | type | input ports (size) &larr; fed by | output ports (size) &rarr; feed |",
        "|---|---|---|---|",
        *rows,
        "",
        "</div>",
    ])
