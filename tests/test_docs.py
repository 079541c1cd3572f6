"""The generated documentation pages are as ``python docs/generate.py`` writes them (run it after a change)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("docs_generate", ROOT / "docs" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GENERATE = _generator()


@pytest.mark.parametrize("path", sorted(GENERATE.pages()), ids=lambda p: p.name)
def test_generated_page_is_up_to_date(path):
    assert path.read_text(encoding="utf-8") == GENERATE.pages()[path], f"run python docs/generate.py ({path.name})"


def test_the_cli_reference_covers_every_command():
    usage = GENERATE.cli_page().split("usage: deconflict [-h] [--version] {", 1)[1].split("}", 1)[0]
    assert sorted(usage.split(",")) == sorted(GENERATE.COMMANDS)


def test_every_document_the_docs_link_exists():
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(((?!https?:)[^)#]+)\)", page.read_text(encoding="utf-8")):
            assert (page.parent / target).exists(), f"{page.name} links {target}"
