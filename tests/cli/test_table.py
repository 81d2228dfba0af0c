"""The plain summary table (stdout not a terminal) draws what rich draws, without rich."""

from __future__ import annotations

import io

from hypothesis import given, settings
from hypothesis import strategies as st
from rich.console import Console
from rich.table import Table

from persimon.cli._table import Out, plain_table

_TEXT = st.text(alphabet="abcdefgh xyz0123456789.-()/→", min_size=1, max_size=12).map(str.strip)
_CELL = _TEXT.filter(bool)


def _rich(title: str | None, columns: list[tuple[str, str]], rows: list[list[str]]) -> str:
    buf = io.StringIO()
    table = Table(title=title)
    for header, justify in columns:
        table.add_column(header, justify=justify)  # type: ignore[arg-type]
    for r in rows:
        table.add_row(*r)
    # A wide console without colour: the table is never shrunk, as in plain_table.
    Console(file=buf, width=400, color_system=None, force_terminal=False).print(table)
    return "\n".join(line.rstrip() for line in buf.getvalue().rstrip("\n").splitlines())


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(_CELL, st.sampled_from(["left", "right"])), min_size=1, max_size=5),
    st.data(),
)
def test_plain_table_matches_rich_cell_for_cell(columns: list[tuple[str, str]],
                                                 data: st.DataObject) -> None:
    rows = data.draw(st.lists(st.lists(_CELL, min_size=len(columns), max_size=len(columns)),
                              max_size=4))
    ours = plain_table(None, columns, rows)
    assert ours == _rich(None, columns, rows)
    # A title narrower than the table is centred over it, as rich does.
    width = len(ours.splitlines()[0])
    title = data.draw(_CELL.filter(lambda t: len(t) < width))
    assert plain_table(title, columns, rows) == _rich(title, columns, rows)


def test_a_title_wider_than_the_table_is_printed_whole() -> None:
    # rich would wrap it to the table's width; a pipe gets it on one line.
    title = "persimon solve (margin) → /a/rather/long/folder/name/solution.json"
    text = plain_table(title, [("robot", "left")], [["r0"]])
    assert text.splitlines()[0] == title


def test_lines_are_printed_verbatim_off_a_terminal(capsys) -> None:  # type: ignore[no-untyped-def]
    out = Out()  # pytest captures stdout: not a terminal
    assert not out.terminal
    out.line("robots[1] waits [bold]0.5 s[/bold]")  # no markup interpretation
    out.table("t", [("a", "left")], [["x"]])
    got = capsys.readouterr().out.splitlines()
    assert got[0] == "robots[1] waits [bold]0.5 s[/bold]"
    assert got[-2] == "│ x │"
