"""Sphinx extension for pad-design: the CLI reference and the preset table, never retyped.

Nothing is retyped: each subcommand's section is its ``--help`` text as argparse prints it.
"""

from __future__ import annotations

import argparse
import os

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:  # argparse has no public accessor for subparsers
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


class CliReference(SphinxDirective):
    """Render ``pad-design --help`` and every ``pad-design COMMAND --help``."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from pad_design.cli.main import build_parser

        os.environ.setdefault("COLUMNS", "88")
        parser = build_parser()
        out: list[nodes.Node] = [nodes.literal_block(text=parser.format_help())]
        for name, sub in _subparsers(parser).items():
            section = nodes.section(ids=[f"cli-{name}"])
            section += nodes.title(text=f"pad-design {name}")
            section += nodes.literal_block(text=sub.format_help())
            out.append(section)
        return out


class PresetTable(SphinxDirective):
    """Render the embedded preset (value, unit, source, note) straight from its TOML."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        import tomllib
        from importlib import resources

        data = tomllib.loads(
            resources.files("pad_design.data").joinpath("pad7344.toml").read_text("utf-8")
        )
        out: list[nodes.Node] = []
        for section in ("motor", "drive", "load"):
            table = nodes.table()
            group = nodes.tgroup(cols=5)
            table += group
            for width in (18, 10, 8, 10, 54):
                group += nodes.colspec(colwidth=width)
            head = nodes.thead()
            group += head
            body = nodes.tbody()
            group += body

            def row(cells, parent):
                r = nodes.row()
                for text in cells:
                    entry = nodes.entry()
                    entry += nodes.paragraph(text=str(text))
                    r += entry
                parent += r

            row(("field", "value", "unit", "source", "note"), head)
            for key, entry in data[section].items():
                row(
                    (
                        key,
                        entry.get("value"),
                        entry.get("unit", ""),
                        entry.get("source", ""),
                        entry.get("note", ""),
                    ),
                    body,
                )
            title = nodes.rubric(text=f"[{section}]")
            out += [title, table]
        return out


def _escape_bars(app, what, name, obj, options, lines):
    """Docstrings write |V| for magnitudes; keep docutils from reading substitutions."""
    for i, line in enumerate(lines):
        lines[i] = line.replace("|", "\\|")


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars)
    app.add_directive("pad-design-cli", CliReference)
    app.add_directive("pad-design-preset", PresetTable)
    return {"parallel_read_safe": True, "version": "1"}
