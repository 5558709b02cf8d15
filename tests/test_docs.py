"""The docs' tables are what ``python -m benchmarks.report`` renders from the committed data: a
number changed by hand in a doc, or data changed without re-rendering, fails here."""

import os
import re
import shutil

from benchmarks import report


def test_committed_docs_equal_their_rendering():
    assert report.differing() == [], "run: python -m benchmarks.report"


def test_a_number_changed_by_hand_is_caught(tmp_path):
    rel = os.path.join("docs", "planners.md")
    os.makedirs(tmp_path / "docs")
    shutil.copy(os.path.join(report.ROOT, rel), tmp_path / rel)
    path = tmp_path / "docs" / "planners.md"
    text = path.read_text()
    m = next(report.MARK.finditer(text))
    body = m.group(3)
    digit = re.search(r"\| (\d)", body.split("\n", 2)[2])  # a number in the first data row
    assert digit is not None
    pos = m.start(3) + len(body.split("\n", 2)[0]) + len(body.split("\n", 2)[1]) + 2 + digit.start(1)
    changed = text[:pos] + str((int(text[pos]) + 1) % 10) + text[pos + 1 :]
    path.write_text(changed)
    assert report.differing([rel], root=str(tmp_path)) == [f"docs/planners.md: table {m.group(2)}"]


def test_every_doc_table_is_marked_and_known():
    for rel in report.DOCS:
        text = open(os.path.join(report.ROOT, rel)).read()
        names = [m.group(2) for m in report.MARK.finditer(text)]
        assert all(n in report.TABLES for n in names)
        # every table of a doc lies between markers (the README's command table excepted)
        unmarked = report.MARK.sub("", text)
        if rel != "README.md":
            assert not re.search(r"^\|.*\|$", unmarked, re.M), rel


def test_the_grid_is_made_from_every_comparison_it_lists():
    import pytest

    from search.errors import InputError

    grid = report._load(report.LEARNED_GRID[0])
    assert grid["files"] == [f"benchmarks/results/{f}.json" for f in report.GRID_FILES]
    with pytest.raises(InputError, match="GRID_FILES"):
        report.t_learned_grid({**grid, "files": grid["files"][:-1]})


def test_the_eecbs_lists_table_has_one_row_per_eecbs_cell_of_the_grid():
    grid = report._load(report.LEARNED_GRID[0])
    rows = report.t_eecbs_lists(grid)
    eecbs = [c for c in grid["cells"] if c["a"].startswith("eecbs@")]
    assert len(rows) - 1 == len(eecbs) > 0  # the ECBS and CBS cells have no list counters
    for row, c in zip(rows[1:], eecbs):
        a, b = c["expansions_by_list"]["both_solved"]
        assert row[:5] == [
            report.short_spec(c["b"]),
            c["env"],
            str(c["agents"]),
            f"{c['time_limit']:g} s",
            str(c["both_solved"]),
        ]
        assert row[5] == " / ".join(f"{100 * v:.0f}%" for v in a) and abs(sum(a) - 1) < 1e-9 and abs(sum(b) - 1) < 1e-9


def test_the_ranker_weights_table_lists_every_feature_largest_weight_first():
    d = {"features": ["a", "b", "c"], "weights": [0.1, -0.5, 0.3], "mean": [1.0, 2.0, 3.0], "scale": [0.5, 1.5, 2.0]}
    head, *rows = report.t_ranker_weights(d)
    assert len(head) == 4
    assert [r[0] for r in rows] == ["b", "c", "a"]
    assert rows[0][1:] == ["-0.500", "2", "1.5"]
    shipped = report._load(report.TABLES["ranker-maze-f-weights"].source)
    names = [r[0] for r in report.t_ranker_weights(shipped)[1:]]
    assert sorted(names) == sorted(shipped["features"])
