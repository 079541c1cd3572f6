"""The command line's main job."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from deconflict_opt.cli import main


@pytest.mark.parametrize("name", ["fig7", "fig8", "fig9"])
def test_example_prints_the_three_manoeuvres(name, capsys):
    assert main(["example", name]) == 0
    out = capsys.readouterr().out
    for word in ("closest approach", "conflict bands", "courses", "speeds (braking)", "course 1 + speed 2"):
        assert word in out
    assert "1.000 mi" in out  # each manoeuvre reaches the permitted distance


def test_figure7_numbers(capsys):
    main(["example"])
    out = capsys.readouterr().out
    assert "0.424 mi" in out and "52.11°" in out and "328.63°" in out


def test_unknown_example_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["example", "fig99"])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_entry_point_is_installed():
    script = Path(sys.executable).with_name("deconflict")
    exe = str(script) if script.exists() else shutil.which("deconflict")
    assert exe, "the 'deconflict' console script is not installed"
    out = subprocess.run([exe, "example", "fig7"], capture_output=True, text=True, check=True).stdout
    assert "Figure 7" in out
