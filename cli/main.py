"""The ``erik`` command line: parses, calls the core, prints; no algorithm lives here.

Each sub-command lives in its own module of this package and exports ``COMMANDS``, a
list of click commands; the group adds the commands of every module imported here.
Errors: an ``ErikError`` (or a click usage error) prints one readable line and exits
with status 2; ``--debug`` shows the full traceback instead. Ctrl-C prints
``erik: interrupted`` and exits 130; SIGTERM / SIGHUP caught by a command
(``erik._atomic.Terminated``) print ``erik: interrupted (SIGTERM); <what was left>`` and
exit with 128 + the signal's number (143, 129), as a shell reports a death by it.
"""

from __future__ import annotations

import os
import sys
import traceback
import warnings
from collections.abc import Sequence
from typing import Any

import click

from erik._atomic import Terminated
from erik.errors import ErikError

from . import animate, demo, evaluate, rig, solvers_cmd, stream, warp
from ._options import compile_notice

#: Commands that compile the solver's kernels right after reading their options: the
#: first-run notice is printed before them (warp and animate print it once their inputs
#: are read, cli/_options.progress).
_COMPILING = ("demo", "evaluate")


def _message(exc: BaseException) -> str:
    """The error's one line; an operating-system error as ``FILE: what`` (``missing.urdf: no
    such file``), the way the readers word theirs, rather than ``[Errno 2] No such file or
    directory: 'missing.urdf'``."""
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        what = exc.strerror[0].lower() + exc.strerror[1:]
        if isinstance(exc, FileNotFoundError):
            folder = os.path.dirname(os.fspath(exc.filename))
            what = "no such file" if not folder or os.path.isdir(folder) else f"no such folder {folder}"
        elif isinstance(exc, IsADirectoryError):
            what = "is a directory, not a file"
        target = f" -> {exc.filename2}" if exc.filename2 is not None else ""
        return f"{exc.filename}{target}: {what}"
    return str(exc)


class _Group(click.Group):
    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.exceptions.Abort, click.ClickException):
            raise
        except (ErikError, OSError, ValueError) as exc:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(f"erik: error: {_message(exc)}", err=True)
            ctx.exit(2)
        except Terminated as exc:  # before KeyboardInterrupt, its base class
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(f"erik: {exc}" + (f"; {exc.note}" if exc.note else ""), err=True)
            ctx.exit(exc.exit_status)
        except KeyboardInterrupt:
            click.echo("erik: interrupted", err=True)
            ctx.exit(130)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--debug", is_flag=True, help="Show full tracebacks on errors.")
@click.version_option(package_name="erik")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """erik: expressive inverse kinematics (ERIK) and classic IK solvers."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    if ctx.invoked_subcommand in _COMPILING:
        compile_notice()


for _module in (demo, evaluate, warp, animate, rig, stream, solvers_cmd):
    for _command in _module.COMMANDS:
        cli.add_command(_command)


def _show_warning(
    message: Warning | str, category: type[Warning], filename: str, lineno: int, file: Any = None, line: Any = None
) -> None:
    """A warning as one line on stderr, ``erik: warning: <message>`` (no source line)."""
    click.echo(f"erik: warning: {message}", err=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Console-script entry point.

    Usage errors (a bad option value, a missing argument) print one line too —
    ``erik: error: …`` with the hint to run ``--help`` — and exit with status 2.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        code = _run(args)
    finally:
        warnings.showwarning = shown
    if argv is not None:
        return code
    sys.exit(code)


def _run(args: list[str]) -> int:
    try:
        # the arguments as given travel in ctx.obj (erik evaluate records its command line)
        code = cli.main(args=args, prog_name="erik", standalone_mode=False, obj={"argv": args})
        code = 0 if code is None else code
    except click.exceptions.UsageError as exc:
        if isinstance(exc, getattr(click.exceptions, "NoArgsIsHelpError", ())) and exc.ctx is not None:
            click.echo(exc.ctx.get_help())
            return 2
        if "--debug" in args:
            raise
        cmd = exc.ctx.command_path if exc.ctx is not None else "erik"
        click.echo(f"erik: error: {exc.format_message()} (see '{cmd} --help')", err=True)
        code = 2
    except click.exceptions.Abort as exc:
        if isinstance(exc.__cause__, Terminated):  # --debug re-raised it: the traceback, same status
            traceback.print_exception(exc.__cause__)
            click.echo(f"erik: {exc.__cause__}", err=True)
            code = exc.__cause__.exit_status
        else:
            click.echo("erik: aborted", err=True)
            code = 1
    except click.ClickException as exc:
        click.echo(f"erik: error: {exc.format_message()}", err=True)
        code = exc.exit_code
    except click.exceptions.Exit as exc:
        code = exc.exit_code
    except SystemExit as exc:
        code = 0 if exc.code is None else int(exc.code) if isinstance(exc.code, int) else 1
    return int(code)


if __name__ == "__main__":  # pragma: no cover
    main()
