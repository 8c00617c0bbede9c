"""Reading the command line's rich tables back, cell by cell."""


def cell(table: str, label: str, column: int) -> str:
    """The cell ``column`` (0: the label) of the rich table row starting with ``label``."""
    rows = [[c.strip() for c in line.split("│")[1:-1]] for line in table.splitlines()
            if line.startswith("│")]
    matches = [r for r in rows if r[0] == label]
    assert len(matches) == 1, (label, [r[0] for r in rows])
    return matches[0][column]
