"""What every solver's parameters share: a frozen dataclass, checked the same way, read from a
mapping or a TOML file.

A solver's ``params`` argument takes its own class, a mapping of that class's fields,
or None for the defaults (:meth:`Params.coerce`).  A wrong type is a TypeError and a
wrong value a ValueError, each naming the class, the field and the value.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any, ClassVar, NoReturn, Self

import numpy as np

from figop_opt._checks import short_repr
from figop_opt.io.reading import read_bytes

__all__ = ["INT_MOST", "Params", "toml_table"]

#: The largest magnitude of an int parameter without a bound of its own: counts and
#: sizes go to compiled kernels and libraries that take 64-bit integers.
INT_MOST = 2**62


def toml_table(data: Mapping[str, Any], table: str, source: str) -> Any:
    """A params file's ``[table]`` table, or its top level when it has none.

    A file whose top level holds tables only (``[gls]``, ``[milp]``, ...) and not
    ``[table]`` has no parameters for this solver: it is refused, rather than read as
    fields named ``gls`` or taken as the defaults without a word.

    Raises
    ------
    ValueError
        Naming the file, the table and the tables it has.
    """
    if table in data:
        return data[table]
    if data and all(isinstance(v, dict) for v in data.values()):
        names = [f"[{k[:20]}]" for k in list(data)[:5]] + (["..."] if len(data) > 5 else [])
        raise ValueError(f"{source} has no [{table}] table (it has {', '.join(names)})")
    return data


class Params:
    """Base of the solvers' parameter dataclasses (each ``@dataclass(frozen=True)``)."""

    #: The table of a TOML file that holds these parameters (else its top level).
    TOML_TABLE: ClassVar[str] = ""

    @classmethod
    def coerce(cls, params: object) -> Self:
        """``params`` as this class: itself, built from a mapping, or the defaults for
        None.

        Raises
        ------
        TypeError
            For anything else, naming the class expected.
        ValueError
            For a mapping with unknown fields or bad values.
        """
        if params is None:
            return cls()
        if isinstance(params, cls):
            return params
        if isinstance(params, Mapping):
            return cls.from_dict(params)
        raise TypeError(
            f"params must be {cls.__name__} or a mapping of its fields, got {type(params).__name__}"
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """Parameters from a mapping; unknown names are a ValueError naming them."""
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(
                f"unknown {cls.__name__} field(s) {', '.join(map(str, unknown))}; "
                f"known: {', '.join(sorted(names))}"
            )
        return cls(**dict(data))

    @classmethod
    def from_toml(cls, path: str | Path) -> Self:
        """Parameters from a TOML file: its ``[TOML_TABLE]`` table, or its top level.

        The file is read as the instance readers read theirs
        (:func:`figop_opt.io.reading.read_bytes`): a FIFO, a device or a file over the
        size cap is refused before it is read.

        Raises
        ------
        FileNotFoundError, FormatError
            For a missing file, or one that is not a regular file or is too large.
        tomllib.TOMLDecodeError, UnicodeDecodeError
            For a file that is not TOML text.
        ValueError
            For a file of other solvers' tables only (see :func:`toml_table`).
        """
        data = tomllib.loads(read_bytes(path).decode("utf-8"))
        table = toml_table(data, cls.TOML_TABLE, str(path)) if cls.TOML_TABLE else data
        return cls.from_dict(table)

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (for JSON and for :meth:`from_dict`)."""
        return asdict(self)  # type: ignore[call-overload,no-any-return]

    # Checks for __post_init__: each names the class, the field and the value.

    def _fail(self, name: str, what: str, error: type[Exception]) -> NoReturn:
        got = short_repr(getattr(self, name))
        raise error(f"{type(self).__name__}.{name} must be {what}, got {got}")

    def _int(
        self, name: str, least: int | None = None, *, optional: bool = False,
        most: int | None = None,
    ) -> None:  # fmt: skip
        """An int (None allowed when ``optional``), at least ``least``, at most ``most``
        (or :data:`INT_MOST`, which every count and size fits below: the kernels and
        the libraries take 64-bit integers)."""
        value = getattr(self, name)
        if value is None and optional:
            return
        if least is not None and most is not None:
            what = f"an int in [{least}, {most}]"
        else:
            what = "an int" + ("" if least is None else f" >= {least}")
        if optional:
            what = "None or " + what
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            self._fail(name, what, TypeError)
        if (least is not None and value < least) or (most is not None and value > most):
            self._fail(name, what, ValueError)
        number = int(value)
        if not -INT_MOST <= number <= INT_MOST:
            self._fail(name, "at most 2**62 in magnitude", ValueError)
        object.__setattr__(self, name, number)

    def _number(
        self,
        name: str,
        low: float = -math.inf,
        high: float = math.inf,
        *,
        open_high: bool = False,
        open_low: bool = False,
        optional: bool = False,
    ) -> None:
        """A finite number in ``[low, high]`` (ends open as asked; None when
        ``optional``)."""
        value = getattr(self, name)
        if value is None and optional:
            return
        if math.isinf(low) and math.isinf(high):
            what = "a finite number"
        elif math.isinf(high):
            what = f"a number {'>' if open_low else '>='} {low:g}"
        else:
            lo, hi = "(" if open_low else "[", ")" if open_high else "]"
            what = f"in {lo}{low:g}, {high:g}{hi}"
        if optional:
            what = "None or " + what
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            self._fail(name, what, TypeError)
        try:
            v = float(value)
        except OverflowError:  # an int past a float's range
            v = math.nan
        if (
            not math.isfinite(v)
            or v < low
            or v > high
            or (open_low and v == low)
            or (open_high and v == high)
        ):
            self._fail(name, what, ValueError)
        object.__setattr__(self, name, v)

    def _bool(self, name: str) -> None:
        if not isinstance(getattr(self, name), bool):
            self._fail(name, "a bool", TypeError)

    def _choice(self, name: str, choices: Sequence[str], *, optional: bool = False) -> None:
        value = getattr(self, name)
        if value is None and optional:
            return
        what = "one of " + ", ".join(repr(c) for c in choices)
        if not isinstance(value, str):
            self._fail(name, what, TypeError)
        if value not in choices:
            self._fail(name, what, ValueError)

    def _text(self, name: str, *, optional: bool = False) -> None:
        value = getattr(self, name)
        if value is None and optional:
            return
        if not isinstance(value, str):
            self._fail(name, ("None or " if optional else "") + "a string", TypeError)
