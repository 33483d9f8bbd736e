"""The numbers `docs/README.md`, `docs/certified.md`, `benchmarks/README.md` and `README.md` quote match the committed
tables they name, to the digits printed (issue 15, item 8).

Each table of such a page is preceded by a comment naming its source (relative to the page) and a field per column:

    <!-- table FOLDER/FILE.csv by KEY: FIELDS | FIELDS | ... -->          a table row per CSV row (KEY)
    <!-- table FOLDER/FILE.csv by KEY across: FIELDS | FIELDS | ... -->   a header cell per CSV row, a field per row

``FIELDS`` is one or more CSV columns (matched in order to the numbers in a cell), each optionally narrowed to a row
by ``@COLUMN=VALUE``, or ``-`` for an unchecked column; ``<!-- table none: WHY -->`` marks a table that quotes no
measured number. A sentence quoting numbers is followed by
``<!-- quote FOLDER/FILE.csv KEY=VALUE [KEY=VALUE]: FIELD=NUMBER ... -->``; each NUMBER must appear in the
paragraph and match. A number matches when it is the table's value rounded to the digits it shows. A ``*`` after a
``T`` in a table that uses stars says the guard backed that optimum off (``phi_backoff > 0``), and its absence
that it did not; a cell starting with "failed" that the point
failed. The command block of `docs/README.md` must be the list `docs/regenerate.py` runs.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import re
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = DOCS / "README.md"

NUMBER = re.compile(r"(?<![\w.])[−-]?\d+(?:\.\d+)?(?:e[−-]?\d+)?(?![\w.])")
LABELS = {
    "simplified complete": "simplified_complete",
    "lgr-3": "lgr",
    "hermite–simpson": "hermite-simpson",
}
"""Row labels as `docs/README.md` writes them, and the key the CSV holds."""


def _value(text: str) -> float:
    return float(text.replace("−", "-"))


def _tolerance(text: str) -> float:
    """Half a unit of the last digit printed: ``0.2714`` → 5e-5, ``5.8e-6`` → 5e-8, ``2619`` → 0.5."""
    mantissa, _, exponent = text.replace("−", "-").lstrip("-").partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals) * (1 + 1e-9)


def _matches(printed: str, value: Any) -> bool:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return False
    return math.isfinite(number) and abs(number - _value(printed)) <= _tolerance(printed)


def _load(name: str, base: Path = DOCS) -> list[dict[str, str]]:
    with open(base / name, newline="") as handle:
        return list(csv.DictReader(handle))


def _same_key(cell: str, value: str) -> bool:
    label = LABELS.get(cell.strip().lower(), cell.strip().lower())
    try:
        return math.isclose(float(label), float(value))
    except ValueError:
        return label == value.strip().lower()


def _row(rows: list[dict[str, str]], conditions: dict[str, str], where: str) -> dict[str, str]:
    found = [r for r in rows if all(_same_key(v, r[k]) for k, v in conditions.items())]
    assert len(found) == 1, f"{where}: {conditions} selects {len(found)} rows"
    return found[0]


def _field(spec: str) -> tuple[str, dict[str, str]]:
    """``final_time@nodes=25`` → (``final_time``, {``nodes``: ``25``})."""
    name, *filters = spec.split("@")
    return name, dict(f.split("=", 1) for f in filters)


def _check_cell(
    cell: str, specs: list[str], rows: list[dict[str, str]], key: dict[str, str], where: str, stars: bool
) -> int:
    """Check one table cell; returns how many numbers it held. In a table that uses ``*`` (``stars``), a ``T`` is
    starred exactly when its optimum was backed off by the guard."""
    if specs == ["-"]:
        return 0
    numbers = NUMBER.findall(cell)
    if cell.strip().lower().startswith("failed"):
        assert _row(rows, key, where)["success"] == "False", f"{where}: says failed, the table says it converged"
        return 0
    expected: list[tuple[str, str, dict[str, str]]] = []  # (field, value, row); a list field holds "v1;v2;..."
    for spec in specs:
        name, filters = _field(spec)
        row = _row(rows, {**key, **filters}, where)
        expected += [(name, v, row) for v in (row[name].split(";") if ";" in row[name] else [row[name]])]
    assert len(numbers) <= len(expected), f"{where}: {cell!r} holds more numbers than its fields {specs}"
    for printed, (name, value, row) in zip(numbers, expected, strict=False):
        assert _matches(printed, value), f"{where}: {printed} is not {name} = {value}"
        if stars and name == "final_time":
            starred = bool(re.search(re.escape(printed) + r"\*", cell))
            assert starred == (float(row["phi_backoff"]) > 0), f"{where}: * must mark exactly the backed-off optima"
    return len(numbers)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _tables(lines: list[str]) -> list[tuple[int, str, list[list[str]]]]:
    """Every ``<!-- table ... -->`` comment: its line number, its text, and the table's rows under it."""
    found = []
    for i, line in enumerate(lines):
        if line.startswith("<!-- table ") and not line.startswith("<!-- table none:"):
            body = []
            for nxt in lines[i + 1 :]:
                if not nxt.startswith("|"):
                    break
                body.append(_cells(nxt))
            found.append((i + 1, line, body))
    return found


TABLE = re.compile(r"<!-- table (\S+) by (\S+?)( across)?: (.*) -->$")
QUOTE = re.compile(r"<!-- quote (\S+) ([^:]+): (.*) -->$")


def _check_table(lineno: int, comment: str, body: list[list[str]], base: Path) -> int:
    match = TABLE.match(comment)
    assert match, f"line {lineno}: unreadable table comment {comment!r}"
    source, key, across, fields = match.groups()
    rows = _load(source, base)
    specs = [f.split() for f in fields.split("|")]
    header, data = body[0], body[2:]
    assert data, f"line {lineno}: no table under the comment"
    stars = any("*" in cell for cells in data for cell in cells)
    checked = 0
    if across:
        assert len(specs) == len(data), f"line {lineno}: {len(specs)} fields for {len(data)} rows"
        for r, (spec, cells) in enumerate(zip(specs, data, strict=True)):
            for label, cell in zip(header[1:], cells[1:], strict=True):
                where = f"line {lineno + 3 + r} ({source}, {key}={label})"
                checked += _check_cell(cell, spec, rows, {key: label}, where, stars)
    else:
        assert len(specs) == len(header) - 1, f"line {lineno}: {len(specs)} fields for {len(header) - 1} columns"
        for r, cells in enumerate(data):
            for spec, cell in zip(specs, cells[1:], strict=True):
                where = f"line {lineno + 3 + r} ({source}, {key}={cells[0]})"
                checked += _check_cell(cell, spec, rows, {key: cells[0]}, where, stars)
    return checked


def _paragraphs(lines: list[str]) -> list[tuple[int, list[str]]]:
    """Blocks of consecutive non-empty lines with their first line number."""
    blocks: list[tuple[int, list[str]]] = []
    start = 0
    for i, line in enumerate([*lines, ""]):
        if not line.strip():
            if i > start:
                blocks.append((start + 1, lines[start:i]))
            start = i + 1
    return blocks


def _check_quote(lineno: int, comment: str, text: str, base: Path) -> int:
    match = QUOTE.match(comment)
    assert match, f"line {lineno}: unreadable quote comment {comment!r}"
    source, keys, pairs = match.groups()
    row = _row(_load(source, base), dict(k.split("=", 1) for k in keys.split()), f"line {lineno} ({source})")
    tokens = set(NUMBER.findall(text))
    count = 0
    for pair in pairs.split():
        name, printed = pair.split("=", 1)
        assert printed in tokens or printed.replace("-", "−") in tokens, f"line {lineno}: {printed} not in its text"
        assert _matches(printed, row[name]), f"line {lineno}: {printed} is not {source} {name} = {row[name]}"
        count += 1
    return count


PAGES = {
    "docs/README.md": (8, 124, 19),
    "benchmarks/README.md": (3, 102, 14),
    "README.md": (0, 0, 3),
    "docs/certified.md": (9, 300, 10),
}
"""Each page that quotes tables (its sources relative to its folder): at least this many tables, table numbers and
quoted numbers (the counts of 2026-12-16), so a page whose comments stopped matching cannot pass by checking nothing.
`docs/certified.md` held 381 table numbers; its floor leaves room for a re-run with fewer refinement rounds."""


@pytest.mark.parametrize("page", PAGES)
def test_every_table_matches_its_source(page):
    path = ROOT / page
    tables = _tables(path.read_text().splitlines())
    assert len(tables) >= PAGES[page][0]
    checked = sum(_check_table(lineno, comment, body, path.parent) for lineno, comment, body in tables)
    assert checked >= PAGES[page][1], checked  # every number of every table


@pytest.mark.parametrize("page", PAGES)
def test_every_quoted_sentence_matches_its_source(page):
    path = ROOT / page
    checked = 0
    for first, block in _paragraphs(path.read_text().splitlines()):
        text = " ".join(line for line in block if not line.startswith("<!--"))
        for offset, line in enumerate(block):
            if line.startswith("<!-- quote "):
                checked += _check_quote(first + offset, line, text, path.parent)
    assert checked >= PAGES[page][2], checked


@pytest.mark.parametrize("page", PAGES)
def test_every_table_has_a_source(page):
    lines = (ROOT / page).read_text().splitlines()
    for i, line in enumerate(lines):
        if line.startswith("|---"):
            above = lines[i - 2] if i >= 2 else ""
            assert above.startswith("<!-- table "), f"{page} line {i - 1}: a table without its source comment"


def test_the_min_time_switch_table_is_the_comparison_s_solve():
    """The saved solves behind the switch times are the comparison's rows: the same T to the last bit."""
    compare = {r["model"]: r["final_time"] for r in _load("compare-min-time/compare.csv")}
    switches = {r["model"]: r["final_time"] for r in _load("compare-min-time/switch_times.csv")}
    assert switches == compare


def _regenerate() -> Any:
    spec = importlib.util.spec_from_file_location("docs_regenerate", DOCS / "regenerate.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up
    spec.loader.exec_module(module)
    return module


def test_the_command_block_is_what_regenerate_runs(capsys):
    regenerate = _regenerate()
    text = README.read_text()
    blocks = re.findall(r"```\n(.*?)```", text, flags=re.S)
    listed = [line for line in blocks[1].splitlines() if line.strip()]
    assert listed == [study.command() for study in regenerate.STUDIES]
    assert regenerate.main(["--list"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[: len(listed)] == listed
    for study in regenerate.STUDIES:  # every folder a study writes, and every table quoted, is committed
        if study.out is not None:
            assert (ROOT / study.out).is_dir(), study.out


def test_every_source_the_page_names_is_written_by_regenerate():
    regenerate = _regenerate()
    folders = {Path(s.out).name for s in regenerate.STUDIES if s.out is not None}
    sources = set(re.findall(r"<!-- (?:table|quote) (\S+?)/", README.read_text()))
    assert sources <= folders, sources - folders


@pytest.mark.parametrize(
    ("printed", "value", "ok"),
    [
        ("0.2714", 0.27143678, True),
        ("0.2714", 0.27146, False),
        ("5.8e-6", 5.807756e-06, True),
        ("5.8e-6", 5.86e-06, False),
        ("−9.3e-2", -0.0933752, True),
        ("2619", 2618.648, True),
        ("0.410", 0.41033, True),
        ("0.411", 0.41033, False),
        ("1.2e-5", "", False),
    ],
)
def test_a_number_matches_to_the_digits_printed(printed, value, ok):
    assert _matches(printed, value) is ok


def _commands(page: str) -> list[str]:
    """Every ``kneeocp ...`` command a page shows in backticks or on a line of its own."""
    text = (ROOT / page).read_text()
    found = re.findall(r"`kneeocp ([^`|]+)`", text) + re.findall(r"^kneeocp (.+)$", text, flags=re.M)
    skip = ("[", "{", "...", "COMMAND")  # the usage synopsis, `kneeocp COMMAND --help`
    return [c for c in found if not any(word in c for word in skip)]


@pytest.mark.parametrize("page", ["README.md", "docs/README.md"])
def test_every_command_the_pages_show_parses(page):
    """A command of the quick start or of the studies' list that the command line no longer takes fails here, before a
    newcomer runs it (parsing only: nothing is solved)."""
    import shlex

    from problems.cli import build_parser

    commands = _commands(page)
    assert len(commands) >= 11, commands  # the quick start's 11 commands; the studies' 11
    for command in commands:
        args = build_parser().parse_args(shlex.split(command))
        assert callable(args.handler), command
