"""What the commands write: the output rule checked before any work, the files written as one set, JSON."""

import click

from ..fileio import write_atomic_many

#: output options whose file format is fixed: the name must end in this suffix
OUTPUT_SUFFIXES = {"plot_path": ".png", "stl_path": ".stl", "threemf_path": ".3mf"}


#: command parameters that name files the command reads (a sweep-report DIRECTORY holds its store)
INPUT_PARAMS = ("study", "measured_path", "directory")


def _check_output_options(*derived, new_folder=None):
    """Refuse, naming the option, before any work: an empty output path, a file name whose suffix is
    not the format written (OUTPUT_SUFFIXES), and any output that breaks the output rule of
    :func:`ctedesign.fileio.check_output_paths` (it would replace an input or another output, is a
    folder, a dangling symlink, in a missing folder, or holds a control character). The outputs are
    the command's ``*_path`` options and ``derived`` ``(label, path)`` pairs: default names (--out)
    and names made from a prefix or in the folder ``new_folder`` that the command creates; the inputs
    are the INPUT_PARAMS the command has."""
    from pathlib import Path

    from ..fileio import OutputPathError, check_output_paths

    ctx = click.get_current_context()
    outputs, inputs = [], []
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if value is None:
            continue
        label = param.opts[0] if param.opts[0].startswith("-") else param.name.upper()
        if param.name in INPUT_PARAMS:
            inputs.append((label, value))
            if param.name == "directory":
                from ..sweep.store import DATABASE_NAME

                inputs.append((f"the store of {label}", str(Path(value) / DATABASE_NAME)))
            continue
        if not param.name.endswith(("_path", "_prefix", "_dir")):
            continue
        if value == "":
            raise click.UsageError(f"{label}: the path is empty")
        suffix = OUTPUT_SUFFIXES.get(param.name)
        if suffix and Path(value).suffix.lower() != suffix:
            raise click.UsageError(f"{label} writes {suffix[1:].upper()}: {value} must end in {suffix}")
        if param.name.endswith("_path"):
            outputs.append((label, value))
    try:
        every = {(label, str(path)): path for label, path in outputs + list(derived) if path is not None}
        check_output_paths([(label, path) for (label, _), path in every.items()], inputs,
                           () if new_folder is None else (new_folder,))
    except OutputPathError as error:
        raise click.UsageError(str(error)) from None


def _check_writable(*paths, derived=()):
    """Refuse, before any work, the output options :func:`_check_output_options` refuses (``paths``
    are the command's output options, checked there by name) and the ``derived`` outputs."""
    del paths  # the options are read from the command's parameters, with their names
    _check_output_options(*derived)


def _check_out_dir(out_dir):
    """An --out folder: created if missing, but its parent must exist (the rule of _check_writable)."""
    from pathlib import Path

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise click.UsageError(f"--out: {out} exists and is not a folder")
    if not out.resolve().parent.is_dir():
        raise click.UsageError(f"--out: cannot create {out}: no such folder {out.resolve().parent}")
    return out


def _wrote(paths, data_on_stdout: bool):
    """One 'wrote PATH' line per file written (stdout, or stderr when stdout carries data)."""
    for path in paths:
        if path and path != "-":
            click.echo(f"wrote {path}", err=data_on_stdout)


def _one_stdout(**paths):
    """At most one output may go to stdout ('-')."""
    dashes = [f"--{name}" for name, path in paths.items() if path == "-"]
    if len(dashes) > 1:
        raise click.UsageError(f"{' and '.join(dashes)}: only one output can go to stdout ('-')")


def _printable_name(path) -> str:
    """A file's name for a comment or a line of text: control characters (a TOML comment may not hold
    them, a newline would split the line) written as Python escapes."""
    from pathlib import Path

    name = Path(path).name
    return name if name.isprintable() else repr(name)[1:-1]


def _emit_json(path, document):
    """Write a JSON document (:func:`_json_text`) to ``path``, or stdout for '-'."""
    if path:
        _write_all([(path, _json_text(document))])


def _write(path: str, data: str | bytes):
    """Write one output file whole (:func:`_write_all`)."""
    _write_all([(path, data)])


def _write_all(files):
    """Write a command's outputs as one set: every ``(path, data)`` file whole, all renamed together
    once all are complete (fileio.write_atomic_many), or none of them; then the one that is '-'
    (stdout). A None path is skipped."""
    files = [(path, data) for path, data in files if path]
    try:
        write_atomic_many([(path, data) for path, data in files if path != "-"])
    except OSError as error:
        raise click.UsageError(f"cannot write {error.filename}: {error.strerror or error}") from None
    for path, data in files:
        if path == "-":
            click.echo(data, nl=False)


def _json_text(document) -> str:
    """A JSON document (a dict, or text already formatted), indented, with no NaN or inf."""
    import json

    return document if isinstance(document, str) else json.dumps(document, indent=2, allow_nan=False) + "\n"

