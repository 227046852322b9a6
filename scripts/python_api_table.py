#!/usr/bin/env python3
"""Writes the CLI flag <-> Python keyword table into docs/python.md (between its BEGIN/END markers), generated
from the built module (rivermetry._api_table). Usage: PYTHONPATH=build/python python3 scripts/python_api_table.py
[--check]: with --check, exits 1 if the document is out of date (what tests/python/test_api.py asserts)."""
import pathlib
import sys

import rivermetry._api_table as table

BEGIN = "<!-- BEGIN generated keyword table (scripts/python_api_table.py) -->"
END = "<!-- END generated keyword table -->"


def main():
    doc = pathlib.Path(__file__).resolve().parents[1] / "docs" / "python.md"
    text = doc.read_text()
    if BEGIN not in text or END not in text:
        sys.exit("%s: the markers %s ... %s are missing" % (doc, BEGIN, END))
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = head + BEGIN + "\n" + table.keyword_table() + "\n" + END + tail
    if "--check" in sys.argv:
        if new != text:
            sys.exit("%s is out of date: run PYTHONPATH=build/python python3 scripts/python_api_table.py" % doc)
        return
    doc.write_text(new)


if __name__ == "__main__":
    main()
