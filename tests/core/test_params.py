"""Every solver's parameters: a frozen dataclass, built from a mapping or TOML, with a
TypeError for a wrong type and a ValueError for a wrong value, both naming the field."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from figop_opt.heuristics.gls import GLSParams
from figop_opt.models.cpsat import CPSATParams
from figop_opt.models.dp import DPParams
from figop_opt.models.dssr import DSSRParams
from figop_opt.models.milp import MILPParams
from figop_opt.models.portfolio import PortfolioParams
from figop_opt.models.routing import RoutingParams
from figop_opt.params import Params

CLASSES: list[type[Params]] = [
    GLSParams, DPParams, DSSRParams, MILPParams, CPSATParams, RoutingParams, PortfolioParams,
]  # fmt: skip

#: (class, field, a value of the wrong type, a value of the right type out of range)
BAD = [
    (GLSParams, "max_ls", 2.5, 0),
    (DPParams, "beam", "64", -1),
    (DSSRParams, "ng_size", 2.5, -1),
    (MILPParams, "segments", 1.5, 0),
    (CPSATParams, "workers", "8", 0),
    (RoutingParams, "copies", 2.5, 0),
    (PortfolioParams, "stage_share", "half", 1.5),
    (MILPParams, "tolerance", "small", 1.0),
    (CPSATParams, "prune", 1, None),
]


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_defaults_mapping_and_toml(cls: type[Params], tmp_path: Path) -> None:
    default = cls()
    assert dataclasses.is_dataclass(default)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(default, dataclasses.fields(default)[0].name, None)  # type: ignore[arg-type]
    assert cls.coerce(None) == default and cls.coerce(default) is default
    assert cls.coerce(default.to_dict()) == default
    assert cls.from_dict({}) == default
    path = tmp_path / "p.toml"
    path.write_text(f"[{cls.TOML_TABLE}]\n", encoding="utf-8")
    assert cls.from_toml(path) == default
    with pytest.raises(ValueError, match=rf"unknown {cls.__name__} field.*speed"):
        cls.from_dict({"speed": 3})
    with pytest.raises(TypeError, match=rf"params must be {cls.__name__} or a mapping"):
        cls.coerce("fast")


@pytest.mark.parametrize(("cls", "field", "wrong_type", "wrong_value"), BAD)
def test_wrong_type_and_wrong_value(
    cls: type[Params], field: str, wrong_type: object, wrong_value: object
) -> None:
    with pytest.raises(TypeError, match=rf"{cls.__name__}\.{field}"):
        cls(**{field: wrong_type})  # type: ignore[call-arg]
    if wrong_value is not None:
        with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field}"):
            cls(**{field: wrong_value})  # type: ignore[call-arg]
