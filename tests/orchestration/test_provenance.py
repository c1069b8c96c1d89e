"""Provenance in every result through the registry, the command line and certify."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from figop_opt import Result
from figop_opt.cli import main
from figop_opt.generate import random_euclidean
from figop_opt.io import write_instance
from figop_opt.orchestration.solvers import SOLVERS, get_solver
from figop_opt.provenance import STACK, instance_digest


@pytest.mark.parametrize("name", ["gls", "dp", "greedy"])
def test_registry_results_say_what_made_them(name: str) -> None:
    inst = random_euclidean(6, seed=1)
    kwargs = {} if SOLVERS[name].exact else {"max_iterations": 5}
    res = get_solver(name).solve(inst, seed=3, time_limit=30.0, **kwargs)
    prov = res.provenance
    assert prov["instance"]["digest"] == instance_digest(inst)
    assert prov["instance"]["n"] == 6 and prov["solver"] == name
    assert prov["seed"] == 3 and prov["time_limit"] == 30.0
    assert set(prov["versions"]) == set(STACK) and prov["versions"]["figop-opt"]
    assert prov["machine"]["cores"] >= 1
    again = Result.from_json(res.to_json())
    assert dict(again.provenance) == json.loads(json.dumps(dict(prov)))


def test_the_digest_follows_the_contents_only() -> None:
    a = random_euclidean(5, seed=2)
    assert instance_digest(a) == instance_digest(a.replace(meta={"note": "x"}))
    assert instance_digest(a) != instance_digest(a.replace(budget=a.budget + 1))


def test_solve_json_names_the_file_and_its_sha256(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import hashlib

    path = tmp_path / "i.json"
    write_instance(random_euclidean(5, seed=0), path)
    capsys.readouterr()
    assert main(["solve", str(path), "--solver", "dp", "--json"]) == 0
    prov = json.loads(capsys.readouterr().out)["provenance"]
    assert prov["instance"]["file"] == "i.json"
    assert prov["instance"]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_non_object_provenance_is_refused() -> None:
    res = get_solver("greedy").solve(random_euclidean(4, seed=0))
    data = res.to_dict()
    data["provenance"] = [1, 2]
    with pytest.raises(ValueError, match="field 'provenance' must be an object"):
        Result.from_dict(data)
