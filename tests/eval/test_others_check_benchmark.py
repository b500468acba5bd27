"""benchmarks/others_check.py: the others' model alone over random apartments."""

from __future__ import annotations

import json

from benchmark_scripts import load_benchmark


def _main():
    return load_benchmark("others_check").main


def test_the_scripted_others_overlap_and_the_avoiding_ones_do_not(tmp_path, capsys) -> None:
    main = _main()
    rows = {}
    for model in ("scripted", "avoiding"):
        out = tmp_path / f"{model}.json"
        assert main(["--seeds", "0", "10", "--model", model, "--json", str(out)]) == 0
        assert capsys.readouterr().out.startswith(f"{model}, seeds 0-9:")
        rows[model] = json.loads(out.read_text())
    assert [r["seed"] for r in rows["scripted"]] == [r["seed"] for r in rows["avoiding"]]
    assert len(rows["avoiding"]) >= 4  # apartments with others among seeds 0-9
    body = 0.5
    assert any(r["closest_to_person_m"] < body for r in rows["scripted"])  # walk-throughs
    assert all(r["closest_to_person_m"] >= body - 0.03 for r in rows["avoiding"])
    assert all(d is not None for r in rows["avoiding"] for d in r["delay_s"])  # all arrive
