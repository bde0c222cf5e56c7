"""The ctedesign click commands as module attributes, for mkdocs-click (``:module: tools.cli_commands``).

``sweep-report`` is ``sweep_report``; ``group`` is the top-level group itself."""

import click

from ctedesign.cli import cli as group

COMMANDS: dict[str, click.Command] = dict(sorted(group.commands.items()))

for _name, _command in COMMANDS.items():
    globals()[_name.replace("-", "_")] = _command
