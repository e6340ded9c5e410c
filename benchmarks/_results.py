"""How the benchmark scripts write their results: a JSON file and its Markdown table beside it."""

from __future__ import annotations

import json
from pathlib import Path


def write_json_md(out: Path, doc: dict, md: str) -> None:
    """Write ``doc`` to ``out`` (JSON, indent 1; values JSON cannot hold become strings) and ``md`` to ``out`` with
    the suffix ``.md``, creating the folder; prints both paths."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1, default=str))
    out.with_suffix(".md").write_text(md)
    print(f"wrote {out} and {out.with_suffix('.md')}")
