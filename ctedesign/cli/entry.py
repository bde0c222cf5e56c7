"""The entry point: ``main`` runs the command group and turns every expected error into one line and an exit code."""

import sys

import click

from ..errors import CtedesignError, SolverError, StoreError
from .group import EXIT_BAD_INPUT, EXIT_FAILED, PipeClosed, cli


class Terminated(BaseException):
    """SIGTERM or SIGHUP, raised in the main thread so that a command stops as on Ctrl-C: workers
    shut down, stores closed, no partial file (a BaseException: no ``except Exception`` holds it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def _stdout_to_devnull():
    """After a broken pipe: point stdout at /dev/null, so that the interpreter's last flush of what is
    still buffered does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout replaced by an object without a descriptor
        pass


def main(argv=None):
    """Entry point: run the CLI and turn every expected error into one line and an exit code.
    SIGTERM and SIGHUP end a command like Ctrl-C ("error: aborted"), with exit 128 + the signal."""
    import signal
    import threading
    import warnings

    handled = (signal.SIGTERM, signal.SIGHUP) if threading.current_thread() is threading.main_thread() else ()
    previous = {signum: signal.signal(signum, _raise_terminated) for signum in handled
                if signal.getsignal(signum) is not signal.SIG_IGN}  # nohup's inherited 'ignore' holds
    try:
        with warnings.catch_warnings():
            # numerical warnings (overflow, invalid value): results are checked for NaN and inf and
            # reported as one error line, not as a warning in front of it
            warnings.simplefilter("ignore", RuntimeWarning)
            code = cli.main(args=argv, prog_name="ctedesign", standalone_mode=False)
    except click.exceptions.Exit as done:
        code = done.exit_code
    except click.exceptions.Abort:
        click.echo("error: aborted", err=True)
        code = 128 + signal.SIGINT
    except Terminated as terminated:
        click.echo(f"error: aborted ({signal.Signals(terminated.signum).name})", err=True)
        code = 128 + terminated.signum
    except click.UsageError as error:
        click.echo(f"error: {error.format_message()}", err=True)
        code = EXIT_BAD_INPUT
    except click.ClickException as error:
        click.echo(f"error: {error.format_message()}", err=True)
        code = error.exit_code
    except (PipeClosed, BrokenPipeError):
        _stdout_to_devnull()
        click.echo("error: the output pipe was closed before the output ended (broken pipe)", err=True)
        code = EXIT_FAILED
    except (SolverError, StoreError) as error:
        click.echo(f"error: {error}", err=True)
        code = EXIT_FAILED
    except CtedesignError as error:
        click.echo(f"error: {error}", err=True)
        code = EXIT_BAD_INPUT
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    sys.exit(code or 0)

