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
    import typer

    from caranx.cli._app import build_command
    from caranx.errors import ParameterError, SimulationError

    args = list(sys.argv[1:] if argv is None else argv)
    command = build_command()
    try:
        rv = command.main(args=args, prog_name="caranx", standalone_mode=False)
    except typer.Exit as exc:
        return int(exc.exit_code)
    except typer.Abort:
        _err("aborted")
        return 130
    except typer.TyperException as exc:  # click-style usage errors (bad flag, bad value)
        ctx = getattr(exc, "ctx", None)
        if type(exc).__name__ == "NoArgsIsHelpError" and ctx is not None:
            print(ctx.get_help())
            return 0
        message = exc.format_message().strip().splitlines()  # type: ignore[attr-defined]
        path = ctx.command_path if ctx is not None else "caranx"
        _err(f"{message[0] if message else type(exc).__name__} (see '{path} --help')")
        return int(getattr(exc, "exit_code", 2))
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


def _err(message: str) -> None:
    print(f"caranx: error: {' '.join(str(message).split())}", file=sys.stderr)
