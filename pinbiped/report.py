"""The paper | pinbiped | note table that every reproduction script prints and saves."""

from __future__ import annotations

import json
from pathlib import Path


def paper_table(rows: list[tuple[str, str, str, str]], out: Path, as_json: bool = False) -> dict:
    """Write ``out/summary.json`` and print the rows (as JSON with ``as_json``); returns the dict."""
    summary = {r[0]: {"paper": r[1], "pinbiped": r[2], "note": r[3]} for r in rows}
    (Path(out) / "summary.json").write_text(json.dumps(summary, indent=1, ensure_ascii=False))
    if as_json:
        print(json.dumps(summary, ensure_ascii=False))
        return summary
    header = ("quantity", "paper", "pinbiped", "note")
    w = [max(len(r[i]) for r in [header, *rows]) for i in range(3)]
    for r in [header, *rows]:
        print(f"{r[0].ljust(w[0])} | {r[1].ljust(w[1])} | {r[2].ljust(w[2])} | {r[3]}")
    return summary
