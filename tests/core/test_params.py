"""Every solver's parameters: a frozen dataclass, built from a mapping or TOML, with a
TypeError for a wrong type and a ValueError for a wrong value, both naming the field."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from figop_opt.heuristics.gls import GLSParams
from figop_opt.models.bnc import BnCParams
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


def _numeric_fields(cls: type[Params]) -> list[str]:
    return [
        f.name
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        if ("int" in str(f.type) or "float" in str(f.type)) and not f.name.startswith("_")
    ]


ALL_CLASSES = [*CLASSES, BnCParams]


@pytest.mark.parametrize("cls", ALL_CLASSES, ids=lambda c: c.__name__)
@pytest.mark.parametrize("value", [10**400, -(10**400), 2**63])
def test_an_int_past_a_float_or_64_bits_is_refused_naming_the_field(
    cls: type[Params], value: int
) -> None:
    """A TOML file's integers have no size (nor have Python's): one past 64 bits or past
    a float's range is a ValueError naming the field, never an OverflowError from the
    kernels or a library, and the message stays short."""
    names = _numeric_fields(cls)
    if value == 2**63:  # a float holds it: only the int fields refuse it
        types = {f.name: str(f.type) for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        names = [name for name in names if "float" not in types[name]]
    else:
        assert names
    for name in names:
        with pytest.raises((ValueError, TypeError), match=rf"{cls.__name__}\.{name} ") as info:
            cls.from_dict({name: value})
        assert len(str(info.value)) < 200


def test_a_params_file_with_a_400_digit_int_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from figop_opt.cli import main
    from figop_opt.generate import random_euclidean
    from figop_opt.io import write_instance

    write_instance(random_euclidean(6, seed=0), tmp_path / "i.json")
    for table, name in [("gls", "move_cap"), ("milp", "mip_gap"), ("cpsat", "linearization_level")]:
        (tmp_path / "p.toml").write_text(f"[{table}]\n{name} = 1{'0' * 400}\n")
        args = ["solve", str(tmp_path / "i.json"), "--solver", table, "--params"]
        code = main([*args, str(tmp_path / "p.toml"), "--time-limit", "1"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and name in err[0] and len(err[0]) < 300, err


def test_a_params_file_of_other_solvers_tables_is_refused_naming_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A file with only a ``[gls]`` table has nothing for the MILP: refused naming the
    file and the tables it has (not read as a field named ``gls``); a file with the
    table, or with fields at the top level, is read as before."""
    from figop_opt.cli import main
    from figop_opt.generate import random_euclidean
    from figop_opt.io import write_instance

    (tmp_path / "p.toml").write_text("[gls]\nmax_alg = 5\n[dp]\nbeam = 4\n")
    refused = r"p\.toml has no \[milp\] table \(it has \[gls\], \[dp\]\)"
    with pytest.raises(ValueError, match=refused):
        MILPParams.from_toml(tmp_path / "p.toml")
    assert GLSParams.from_toml(tmp_path / "p.toml").max_alg == 5
    (tmp_path / "top.toml").write_text("mip_gap = 0.5\n")
    assert MILPParams.from_toml(tmp_path / "top.toml").mip_gap == 0.5
    write_instance(random_euclidean(6, seed=0), tmp_path / "i.json")
    args = ["solve", str(tmp_path / "i.json"), "--solver", "milp", "--time-limit", "1"]
    assert main([*args, "--params", str(tmp_path / "p.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no [milp] table" in err[0]
