"""The README's Python examples run as written (in order, sharing one namespace)."""

import re
import warnings
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # (make test-fast leaves it out)

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, "the README has no Python example"
    namespace: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for block in blocks:
            exec(compile(block, str(README), "exec"), namespace)  # noqa: S102 - our own documentation
    out = capsys.readouterr().out
    assert "Status.OPTIMAL" in out and "0.42" in out
