"""docs/scenario.md is generated from the scenario's field declarations and kept in sync."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

from workbench.scenario import Scenario, field_docs, list_presets
from workbench.scenario_doc import main, render

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "scenario.md"


def test_committed_page_is_the_generated_one() -> None:
    assert DOC.read_text(encoding="utf-8") == render(), (
        "docs/scenario.md is out of date: run python -m workbench.scenario_doc --out docs/scenario.md")


def _rows(text: str) -> dict[str, dict[str, tuple[str, str, str]]]:
    """``{section: {key: (default, allowed, meaning)}}`` read back from the page's tables."""
    out: dict[str, dict[str, tuple[str, str, str]]] = {}
    section = None
    for line in text.splitlines():
        heading = re.fullmatch(r"## \[(\w+)\]", line)
        if heading:
            section = heading.group(1)
            out[section] = {}
            continue
        if line.startswith("## "):
            section = None
        row = re.fullmatch(r"\| `(\w+)` \| `(.*)` \| (.*) \| (.*) \|", line)
        if section and row:
            key, default, allowed, meaning = row.groups()
            out[section][key] = (default, allowed.replace("\\|", "|"), meaning.replace("\\|", "|"))
    return out


def test_every_field_is_documented_with_a_default_toml_reads_back() -> None:
    rows = _rows(render())
    docs = field_docs()
    assert list(rows) == list(docs)
    defaults = Scenario().to_dict()
    for section, entries in docs.items():
        assert list(rows[section]) == list(entries), section
        for key, (_, allowed, meaning) in entries.items():
            default, allowed_doc, meaning_doc = rows[section][key]
            # the default is written as a TOML value that reads back to the scenario's default
            assert tomllib.loads(f"v = {default}")["v"] == defaults[section][key], (section, key, default)
            assert allowed_doc == allowed and meaning_doc == meaning


def test_every_shipped_preset_is_listed() -> None:
    text = render()
    for path in list_presets():
        assert f"| `{path.stem}` |" in text


def test_check_flags_a_stale_page(tmp_path: Path) -> None:
    stale = tmp_path / "scenario.md"
    stale.write_text(render().replace("| `w1` |", "| `w_one` |"), encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "workbench.scenario_doc", "--check", str(stale)],
                          capture_output=True, text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 1 and "out of date" in proc.stderr
    assert main(["--out", str(stale)]) == 0
    assert main(["--check", str(stale)]) == 0
    assert main(["--check", str(tmp_path / "missing.md")]) == 1
