"""The planted-bug set of ``benchmarks.mutants`` stays in step with the code it plants into."""

import os

import pytest

from benchmarks import mutants

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("m", mutants.MUTANTS, ids=[m.name for m in mutants.MUTANTS])
def test_each_mutant_plants_one_change_where_its_line_is(m, tmp_path):
    with open(os.path.join(ROOT, m.path)) as f:
        text = f.read()
    assert text.count(m.old) == 1, f"{m.name}: {m.path} changed; update the mutant's line"
    dst = tmp_path / m.path
    dst.parent.mkdir(parents=True)
    dst.write_text(text)
    mutants.apply(m, str(tmp_path))
    changed = dst.read_text()
    assert changed != text and changed.count(m.new) >= 1
    # one line changed (the mutant's old text may span a line of context)
    diff = [(a, b) for a, b in zip(text.splitlines(), changed.splitlines()) if a != b]
    assert len(diff) == 1 and len(text.splitlines()) == len(changed.splitlines())


def test_the_report_lists_every_mutant_killed():
    import json

    with open(os.path.join(ROOT, "benchmarks/results/mutants.json")) as f:
        report = json.load(f)
    assert list(report["mutants"]) == [m.name for m in mutants.MUTANTS]
    assert not report["baseline"]["killed"]
    assert all(r["killed"] for r in report["mutants"].values())


def test_unknown_mutant_is_refused(capsys):
    assert mutants.main(["--only", "no-such-mutant"]) == 2
    assert "unknown mutant" in capsys.readouterr().err
