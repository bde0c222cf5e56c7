"""MkDocs hooks: the repository root on sys.path, so that the pages can name ``tools.cli_commands``
(the click commands) and ``ctedesign`` without an install; and the nav's ``Commands`` entry
expanded into the index and one page per command (docs/reference/commands/*.md, written by
tools/docs_reference.py), so that a new command needs no edit of mkdocs.yml."""

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
COMMANDS_INDEX = "reference/commands/index.md"


def on_config(config):
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    pages = sorted(p.name for p in (Path(config["docs_dir"]) / "reference" / "commands").glob("*.md"))
    entries = [{"Overview": COMMANDS_INDEX}] + [
        {f"ctedesign {name.removesuffix('.md')}": f"reference/commands/{name}"} for name in pages if name != "index.md"]
    _expand(config["nav"], entries)
    return config


def _expand(nav, entries):
    """Replace the nav item whose page is the commands index by a section of ``entries``."""
    for i, item in enumerate(nav):
        if isinstance(item, dict):
            (title, value), = item.items()
            if value == COMMANDS_INDEX:
                nav[i] = {title: entries}
            elif isinstance(value, list):
                _expand(value, entries)
