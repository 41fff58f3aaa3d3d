"""Shared CLI pieces: design selection, override flags, list parsing, output."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from caranx.errors import ParameterError

DesignOpt = Annotated[
    str,
    typer.Option(
        "--design",
        "-d",
        help="Preset name (see 'caranx presets') or path to a TOML design file.",
    ),
]
C1Opt = Annotated[float | None, typer.Option("--c1", help="Linear amplitude envelope c1 (-).")]
C2Opt = Annotated[float | None, typer.Option("--c2", help="Quadratic amplitude envelope c2 (1/m).")]
KOpt = Annotated[float | None, typer.Option("--k", help="Body wave number k (rad/m).")]
WavelengthOpt = Annotated[
    float | None, typer.Option("--wavelength", help="Body wavelength lambda (m); instead of --k.")
]
FOpt = Annotated[float | None, typer.Option("--f", help="Tail-beat frequency f (Hz).")]
MOpt = Annotated[int | None, typer.Option("--M", help="Postures (table rows) per period, >= 2.")]
LinksOpt = Annotated[
    str | None, typer.Option("--links", help="Link lengths in m, comma-separated: L1,L2,...")
]
MethodOpt = Annotated[str | None, typer.Option("--method", help="Fit method: chord or area.")]
BiasOpt = Annotated[
    str | None,
    typer.Option("--bias-deg", help="Per-joint bias in degrees, comma-separated (+ = right)."),
]
PhaseOpt = Annotated[
    int | None,
    typer.Option("--phase-sign", help="Sign of the w t term: -1 (head to tail, default) or +1."),
]


def parse_floats(flag: str, text: str | None) -> list[float] | None:
    """Parse ``"a,b,c"`` into floats, naming ``flag`` if it is malformed."""
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    if not parts or any(p == "" for p in parts):
        raise ParameterError(f"{flag} must be comma-separated numbers, got {text!r}")
    out = []
    for p in parts:
        try:
            x = float(p)
        except ValueError:
            raise ParameterError(f"{flag} must be comma-separated numbers, got {text!r}") from None
        if not math.isfinite(x):
            raise ParameterError(f"{flag} values must be finite, got {p!r}")
        out.append(x)
    return out


def load(design: str):  # type: ignore[no-untyped-def]
    """A preset by name, or a TOML design by path."""
    from caranx.design import load_design
    from caranx.presets import PRESETS, get_preset

    if design in PRESETS:
        return get_preset(design)
    if design.endswith(".toml") or Path(design).exists():
        return load_design(design)
    return get_preset(design)  # raises a ParameterError listing the presets


def resolve_design(
    design: str,
    *,
    c1: float | None = None,
    c2: float | None = None,
    k: float | None = None,
    wavelength: float | None = None,
    f: float | None = None,
    M: int | None = None,
    links: str | None = None,
    method: str | None = None,
    bias_deg: str | None = None,
    phase_sign: int | None = None,
):  # type: ignore[no-untyped-def]
    """Load a design and apply the override flags."""
    base = load(design)
    bias = parse_floats("--bias-deg", bias_deg)
    return base.with_overrides(
        c1=c1,
        c2=c2,
        k=k,
        wavelength_m=wavelength,
        f=f,
        M=M,
        method=method,
        phase_sign=phase_sign,
        links_m=parse_floats("--links", links),
        bias_rad=None if bias is None else [math.radians(b) for b in bias],
    )


FORMATS = ("text", "csv", "json")


def check_format(fmt: str, allowed: tuple[str, ...] = FORMATS) -> str:
    """Validate a ``--format`` value."""
    if fmt not in allowed:
        raise ParameterError(f"--format must be one of {', '.join(allowed)}; got {fmt!r}")
    return fmt


def print_json(data: Any) -> None:
    """Print JSON to stdout."""
    sys.stdout.write(json.dumps(data, indent=2, allow_nan=False) + "\n")


_DESIGN_PARAMS: dict[str, tuple[Any, Any]] = {
    "design": (DesignOpt, "paper"),
    "c1": (C1Opt, None),
    "c2": (C2Opt, None),
    "k": (KOpt, None),
    "wavelength": (WavelengthOpt, None),
    "f": (FOpt, None),
    "M": (MOpt, None),
    "links": (LinksOpt, None),
    "method": (MethodOpt, None),
    "bias_deg": (BiasOpt, None),
    "phase_sign": (PhaseOpt, None),
}


def with_design(func: Any) -> Any:
    """Give a command the ``--design`` option and every override flag.

    The wrapped function receives ``design`` (a resolved :class:`~caranx.design.Design`) and
    ``design_label`` (the preset name or file given) instead of the raw flags.
    """
    import functools
    import inspect
    import typing

    sig = inspect.signature(func)
    hints = typing.get_type_hints(func, include_extras=True)
    own = [
        p.replace(annotation=hints.get(p.name, p.annotation))
        for p in sig.parameters.values()
        if p.name not in ("design", "design_label")
    ]
    extra = [
        inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, annotation=ann, default=default)
        for name, (ann, default) in _DESIGN_PARAMS.items()
    ]

    @functools.wraps(func)
    def wrapper(**kwargs: Any) -> Any:
        flags = {name: kwargs.pop(name) for name in _DESIGN_PARAMS}
        label = flags.pop("design")
        kwargs["design"] = resolve_design(label, **flags)
        kwargs["design_label"] = label
        return func(**kwargs)

    wrapper.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=[p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own] + extra
    )
    return wrapper
