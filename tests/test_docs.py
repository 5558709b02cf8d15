"""The docs' tables are what ``python -m benchmarks.report`` renders from the committed data: a
number changed by hand in a doc, or data changed without re-rendering, fails here."""

import os
import re
import shutil

from benchmarks import report


def test_committed_docs_equal_their_rendering():
    assert report.differing() == [], "run: python -m benchmarks.report"


def test_a_number_changed_by_hand_is_caught(tmp_path):
    for rel in report.DOCS:
        os.makedirs(tmp_path / os.path.dirname(rel), exist_ok=True)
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
    assert report.differing(root=str(tmp_path)) == [f"docs/planners.md: table {m.group(2)}"]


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
