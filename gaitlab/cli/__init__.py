"""The ``gaitlab`` command line: a thin layer over the stage functions.

Subcommands live in ``gaitlab/cli/<name>.py`` and are imported only when invoked
(:class:`LazyGroup`), so ``gaitlab --help`` stays fast (no numpy / pinocchio import) while each
subcommand module keeps its imports at module level.  Every command speaks one vocabulary
(``gaitlab/cli/options.py``): ``-o, --out`` for what it writes, ``--side left|right[|both]``.  Every user-input problem
is reported as one line, ``gaitlab: error: FILE: what is wrong``, with exit code 3;
usage errors exit 2; no traceback reaches the user.
"""

from __future__ import annotations

import importlib
import logging
import os
import sys
from typing import NamedTuple

import click

from gaitlab import __version__
from gaitlab.allocator import tune_allocator
from gaitlab.errors import DatasetMissing, GaitlabError, InputError


class Command(NamedTuple):
    """A subcommand, imported only when invoked.

    Attributes
    ----------
    module
        The module that defines it (``gaitlab.cli.<name>``).
    help
        Its one-line help, shown by ``gaitlab --help`` without importing ``module``.
    attr
        Its click command in ``module``; None when named like the subcommand.
    """

    module: str
    help: str
    attr: str | None = None


#: name -> :class:`Command`.  Help text is here so ``--help`` imports nothing.
COMMANDS: dict[str, Command] = {
    "info": Command("gaitlab.cli.ingest", "Summarise a recording (markers, rates, plates, events)."),
    "ingest": Command("gaitlab.cli.ingest", "Read a recording into a gaitlab trial directory."),
    "data": Command("gaitlab.cli.data", "List, locate, verify and fetch registry datasets."),
    "id": Command("gaitlab.cli.id", "Sagittal 7-link inverse dynamics (Pinocchio).", attr="id_cmd"),
    "phases": Command("gaitlab.cli.phases", "Gait events and CP / CD / PP / SW phases."),
    "stiffness": Command("gaitlab.cli.phases", "Ankle quasi-stiffness per phase."),
    "echo": Command("gaitlab.cli.echo", "Echo-control ANN: train, evaluate, predict."),
    "prosthesis": Command("gaitlab.cli.prosthesis", "Prosthesis models: AVSPA, SEA, admittance."),
    "stability": Command("gaitlab.cli.stability", "Lyapunov exponents and margins of stability."),
    "run": Command("gaitlab.cli.pipeline", "Run a pipeline TOML with caching."),
    "batch": Command("gaitlab.cli.pipeline", "Run a pipeline over many trials on Dask."),
    "corpus": Command("gaitlab.cli.corpus", "Run every stage on the real-trial corpus; one row per trial."),
}


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Every subcommand name, sorted (nothing imported).

        Parameters
        ----------
        ctx
            The click context.
        """
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        """Import and return subcommand ``name`` (a stand-in saying why when its module cannot be imported).

        Parameters
        ----------
        ctx
            The click context.
        name
            A key of :data:`COMMANDS`.
        """
        if name not in COMMANDS:
            return None
        cmd = COMMANDS[name]
        try:
            return getattr(importlib.import_module(cmd.module), cmd.attr or name)
        except (ImportError, AttributeError) as exc:
            help_text = cmd.help
            reason = str(exc)

            @click.command(name=name, help=help_text, context_settings={"ignore_unknown_options": True})
            @click.argument("args", nargs=-1, type=click.UNPROCESSED)
            def unavailable(args: tuple[str, ...]) -> None:
                raise click.ClickException(f"'{name}' is not available in this build ({reason})")

            return unavailable

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The ``Commands`` section of ``--help`` from :data:`COMMANDS`' one-line help (nothing imported).

        Parameters
        ----------
        ctx
            The click context.
        formatter
            Click's help formatter.
        """
        rows = [(name, COMMANDS[name].help) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="gaitlab")
@click.option("-q", "--quiet", is_flag=True, help="No progress bars or log messages.")
@click.option("-v", "--verbose", is_flag=True, help="Log each stage's inputs, outputs and time.")
@click.pass_context
def cli(ctx: click.Context, quiet: bool, verbose: bool) -> None:
    """gaitlab: from raw gait recordings to design and stability figures."""
    ctx.ensure_object(dict)
    ctx.obj["quiet"] = quiet
    ctx.obj["verbose"] = verbose
    level = logging.WARNING if quiet else (logging.INFO if verbose else logging.WARNING)
    logging.basicConfig(level=level, format="gaitlab: %(message)s", stream=sys.stderr)


def fail(message: str, code: int = 3) -> None:
    """Print one error line and exit.

    Parameters
    ----------
    message
        What went wrong (whitespace collapsed to one line).
    code
        Exit status (3: bad input, 2: usage, 1: internal error, 130: interrupted).
    """
    click.echo(f"gaitlab: error: {' '.join(str(message).split())}", err=True)
    sys.exit(code)


def main(argv: list[str] | None = None) -> None:
    """Console entry point: map every failure to one line and an exit code.

    Parameters
    ----------
    argv
        Command-line arguments without the program name (None: ``sys.argv[1:]``).
    """
    tune_allocator()
    try:
        cli.main(args=argv, prog_name="gaitlab", standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        fail("aborted", 130)
    except click.UsageError as exc:
        hint = f"\nTry 'gaitlab {exc.ctx.command_path.split(' ', 1)[-1] if exc.ctx else ''} --help'." if exc.ctx else ""
        click.echo(f"gaitlab: error: {exc.format_message()}{hint}", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        fail(exc.format_message(), 3 if isinstance(exc, click.FileError | click.BadParameter) else 2)
    except InputError as exc:
        fail(exc.one_line(), 3)
    except DatasetMissing as exc:
        fail(str(exc), 3)
    except GaitlabError as exc:
        fail(str(exc), 3)
    except MemoryError:
        fail("input needs more memory than allowed (a corrupt or absurdly large file?)", 3)
    except KeyboardInterrupt:
        fail("interrupted", 130)
    except Exception as exc:  # noqa: BLE001 — last resort: never a traceback
        if os.environ.get("GAITLAB_DEBUG"):
            raise
        fail(f"internal error ({type(exc).__name__}: {exc}); rerun with GAITLAB_DEBUG=1 for details", 1)


if __name__ == "__main__":  # pragma: no cover
    main()
