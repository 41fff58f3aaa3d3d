"""The ``caranx`` command line: parse, load, call the library, print, map errors to exit codes.

Exit status: 0 success; 2 bad input (a :class:`~caranx.errors.ParameterError` or a malformed
flag); 1 a failed computation or output (:class:`~caranx.errors.SimulationError`, an I/O
error); 130 interrupted. Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default: ``sys.argv[1:]``) and return the exit status."""
    click = _click_namespace()

    from caranx.cli._app import build_command
    from caranx.errors import ParameterError, SimulationError

    args = list(sys.argv[1:] if argv is None else argv)
    command = build_command()
    try:
        rv = command.main(args=args, prog_name="caranx", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.exceptions.Abort:
        _err("aborted")
        return 130
    except click.UsageError as exc:
        hint = f" (see 'caranx {exc.ctx.command_path.split(' ', 1)[1]} --help')" if (
            exc.ctx is not None and " " in exc.ctx.command_path
        ) else " (see 'caranx --help')"
        _err(f"{exc.format_message().splitlines()[0]}{hint}")
        return 2
    except click.ClickException as exc:
        _err(exc.format_message().splitlines()[0])
        return exc.exit_code
    except ParameterError as exc:
        _err(str(exc))
        return 2
    except SimulationError as exc:
        _err(str(exc))
        return 1
    except OSError as exc:
        _err(f"{exc.strerror or exc}: {exc.filename}" if exc.filename else str(exc))
        return 1
    except KeyboardInterrupt:
        _err("interrupted")
        return 130
    return int(rv) if isinstance(rv, int) else 0


def _click_namespace():  # type: ignore[no-untyped-def]
    """Click's exception classes: from ``click`` or, for Typer >= 0.26, its vendored copy."""
    try:
        import click

        return click
    except ImportError:
        from types import SimpleNamespace

        from typer import exceptions as te
        from typer._click import exceptions as ce

        return SimpleNamespace(
            exceptions=SimpleNamespace(Exit=te.Exit, Abort=te.Abort),
            UsageError=ce.UsageError,
            ClickException=ce.ClickException,
        )


def _err(message: str) -> None:
    print(f"caranx: error: {' '.join(str(message).split())}", file=sys.stderr)
