"""Argument helpers shared by the ``figop`` command files (:mod:`figop_opt.cli` and
:mod:`figop_opt.cli.world`): the one-line error contract, number and list parsers."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import NoReturn

from figop_opt.frontload import PAPER_FIG, Constant, Exponential, Frontload, Logistic
from figop_opt.io.errors import INTEGER, NUMBER
from figop_opt.threads import max_workers

__all__ = [
    "EXIT_BAD_INPUT",
    "UsageError",
    "check_distinct",
    "check_output",
    "float_list",
    "frontload_arg",
    "int_arg",
    "int_list",
    "max_iterations_arg",
    "number",
    "seed_arg",
    "time_limit_arg",
]

EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """Bad input on the command line: reported in one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # One line, not argparse's usage block: the contract for bad input.
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def number(text: str, *, name: str, minimum: float | None = None, strict: bool = False) -> float:
    if text.strip().lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
    if not NUMBER.fullmatch(text.strip()):
        raise argparse.ArgumentTypeError(f"{name} must be a number, got {text[:60]!r}")
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
    if minimum is not None and (value < minimum or (strict and value == minimum)):
        rel = ">" if strict else ">="
        raise argparse.ArgumentTypeError(f"{name} must be {rel} {minimum:g}, got {text!r}")
    return value


def int_arg(text: str, *, name: str, minimum: int, maximum: int | None = None) -> int:
    if not INTEGER.fullmatch(text.strip()) or len(text.strip()) > 19:
        raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text[:60]!r}")
    value = int(text)
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{name} must be >= {minimum}, got {text!r}")
    if maximum is not None and value > maximum:
        raise argparse.ArgumentTypeError(f"{name} must be at most {maximum}, got {text!r}")
    return value


def workers_arg(text: str) -> int:
    """``--workers``: a process count, from 1 to :func:`figop_opt.threads.max_workers`."""
    return int_arg(text, name="--workers", minimum=1, maximum=max_workers())


def threads_arg(text: str) -> int:
    """``--threads``: a thread count, at least 1."""
    return int_arg(text, name="--threads", minimum=1)


def time_limit_arg(text: str) -> float:
    return number(text, name="--time-limit", minimum=0.0)


def seed_arg(text: str) -> int:
    return int_arg(text, name="--seed", minimum=0)


def max_iterations_arg(text: str) -> int:
    return int_arg(text, name="--max-iterations", minimum=0)


def frontload_arg(text: str) -> Frontload:
    """``logistic[:k1,k2,k3]``, ``exponential[:gamma,k]`` or ``constant``: all the
    parameters of the form or none (its defaults)."""
    kind, _, args = text.partition(":")
    tokens = [x.strip() for x in args.split(",")] if args else []
    if not all(NUMBER.fullmatch(x) for x in tokens):
        raise argparse.ArgumentTypeError(
            f"--frontload parameters must be numbers, got {args[:60]!r}"
        )
    values = [float(x) for x in tokens]
    arity = {"logistic": 3, "exponential": 2}.get(kind)
    if arity is not None and values and len(values) != arity:
        names = "k1,k2,k3" if kind == "logistic" else "gamma,k"
        raise argparse.ArgumentTypeError(
            f"--frontload {kind} takes {arity} parameters ({names}) or none, got {len(values)}"
        )
    try:
        if kind == "logistic":
            return Logistic(*values) if values else PAPER_FIG
        if kind == "exponential":
            return Exponential(*values) if values else Exponential(0.7, 50.0)
        if kind == "constant" and not values:
            return Constant()
    except (TypeError, ValueError) as exc:
        raise argparse.ArgumentTypeError(f"--frontload {text!r}: {exc}") from None
    raise argparse.ArgumentTypeError(
        f"--frontload must be logistic[:k1,k2,k3], exponential[:gamma,k] or constant, got {text!r}"
    )


def int_list(name: str, minimum: int, maximum: int | None = None) -> Callable[[str], list[int]]:
    def parse(text: str) -> list[int]:
        values = [
            int_arg(tok.strip(), name=name, minimum=minimum, maximum=maximum)
            for tok in text.split(",")
        ]
        if not values:
            raise argparse.ArgumentTypeError(f"{name} needs at least one value")
        return values

    return parse


def float_list(name: str) -> Callable[[str], list[float]]:
    def parse(text: str) -> list[float]:
        return [number(tok.strip(), name=name, minimum=0.0, strict=True) for tok in text.split(",")]

    return parse


def check_once(option: str, names: Sequence[str], canonical: Callable[[str], str] = str) -> None:
    """Refuse a name given twice in a list option, as ``canonical`` names it (two
    aliases of one planner are one); a name it refuses (ValueError) is left to the
    caller's own message.

    Raises
    ------
    UsageError
        Naming the option, the name and how it was given both times.
    """
    seen: dict[str, str] = {}
    for name in names:
        try:
            key = canonical(name)
        except ValueError:
            continue
        if key in seen:
            raise UsageError(f"{option}: {key} is given twice ({seen[key]}, {name})")
        seen[key] = name


def check_distinct(outputs: Mapping[str, str | None]) -> None:
    """Refuse two outputs that are one file: the same name, a symlink to the other, or
    another hard link of it (each option would write over the other's file).

    ``outputs`` maps each option's name (``"--out"``) to its value (None: not given).
    """
    seen: list[tuple[str, str]] = []
    for option, path in outputs.items():
        if path is None:
            continue
        for other, earlier in seen:
            same = os.path.realpath(path) == os.path.realpath(earlier)
            if not same and os.path.exists(path) and os.path.exists(earlier):
                same = os.path.samefile(path, earlier)
            if same:
                raise UsageError(
                    f"{other} {earlier!r} and {option} {path!r} are one file; "
                    "give them different files"
                )
        seen.append((option, path))


def check_output(
    path: str | None,
    *,
    inputs: Sequence[str | None] = (),
    suffixes: Sequence[str] = (),
    folder: bool = False,
) -> None:
    """Refuse an output before any work is done: a file (or, with ``folder``, a folder)
    that cannot be written there, one that is an input, or one whose extension is not
    among ``suffixes`` (the format written)."""
    if path is None:
        return
    out = Path(path)
    if suffixes and out.suffix.lower() not in suffixes:
        raise UsageError(f"{path}: the output is written as {' or '.join(suffixes)}; "
                         "give it that extension")  # fmt: skip
    parent = out.parent
    if folder:
        if out.exists() and not out.is_dir():
            raise UsageError(f"{path}: exists and is not a directory")
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
    elif not parent.is_dir():
        raise UsageError(f"{path}: directory {str(parent)!r} does not exist")
    if not folder and out.is_dir():
        raise UsageError(f"{path}: is a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{path}: directory {str(parent)!r} is not writable")
    if folder and out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise UsageError(f"{path}: is not writable")
    for given in inputs:
        if given is None or not Path(given).exists() or not out.exists():
            continue
        if os.path.samefile(given, out):
            raise UsageError(f"{path}: is the input {given}; the output would overwrite the input")
