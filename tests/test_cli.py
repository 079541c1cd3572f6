"""The command line's main job."""

import math
import shutil
import signal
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


def test_version_is_the_package_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"deconflict {version('deconflict_opt')}"


def test_help_lists_every_exit_code(capsys):
    from deconflict_opt import cli

    with pytest.raises(SystemExit):
        main(["--help"])
    table = capsys.readouterr().out.split("exit codes:")[1].split("encounter file schema")[0]
    codes = [line.split()[0] for line in table.splitlines() if line.strip()]
    assert codes == ["0", "1", "2", str(cli.EXIT_CUT_SHORT), str(cli.EXIT_INTERRUPTED), str(cli.EXIT_BROKEN_PIPE)]


def test_entry_point_is_installed():
    script = Path(sys.executable).with_name("deconflict")
    exe = str(script) if script.exists() else shutil.which("deconflict")
    assert exe, "the 'deconflict' console script is not installed"
    out = subprocess.run([exe, "example", "fig7"], capture_output=True, text=True, check=True).stdout
    assert "Figure 7" in out


# ------------------------------------------------------------ encounter files

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"


def test_solve_prints_the_tables(capsys):
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml")]) == 0
    out = capsys.readouterr().out
    for word in ("UAV1", "UAV2", "course (deg)", "speed (kn)", "time loss", "UAV1-UAV2", "flown min (mi)",
                 "status optimal", "verified by independent simulation: yes"):
        assert word in out, word


def test_solve_json_is_machine_readable(capsys):
    import json
    import math

    from deconflict_opt.analytic import closest_approach
    from deconflict_opt.scenario import load_encounter

    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--method", "sqp", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and out["verified"] and out["objective"] > 0
    assert [m["uav"] for m in out["manoeuvres"]] == ["UAV1", "UAV2"]
    assert [(s["first"], s["second"]) for s in out["separations"]] == [("UAV1", "UAV2")]
    # independent check: the printed courses give D_min = d_min by the closed-form closest approach
    m1, m2 = out["manoeuvres"]
    pair = load_encounter(EXAMPLES_DIR / "fig7.toml").pair().with_motion(m1["course_deg"], m1["speed"],
                                                                          m2["course_deg"], m2["speed"])
    assert math.isclose(closest_approach(pair).distance, out["d_min"], rel_tol=1e-6)


def test_solve_analytic_on_a_pair(capsys):
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--method", "analytic"]) == 0
    out = capsys.readouterr().out
    assert "52.11°" in out and "328.63°" in out and "acceptable: yes" in out


def test_analytic_pair_manoeuvre_fails_with_the_third_uav(capsys):
    import json

    assert main(["solve", str(EXAMPLES_DIR / "three_uav.toml"), "--method", "analytic", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["acceptable"] is False and len(out["separations"]) == 3
    # a script reading the status must not fly it: UAV1 and UAV2 would pass 0.261 mi apart
    assert out["status"] == "infeasible" and "UAV1-UAV2" in out["reason"]


def _analytic_json(path, capsys):
    import json

    code = main(["solve", str(path), "--method", "analytic", "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_analytic_keeps_the_courses_of_uavs_that_may_not_turn(capsys):
    code, out = _analytic_json(EXAMPLES_DIR / "fig9.toml", capsys)  # can_turn = false: braking only
    assert code == 0 and out["status"] == "optimal" and out["manoeuvre"] == "speeds"
    assert [m["course_deg"] for m in out["manoeuvres"]] == [90.0, 180.0]
    assert out["manoeuvres"][0]["speed"] < 17 * 0.514444 and out["separations"][0]["distance"] >= 1852 * (1 - 1e-9)


def test_analytic_non_cooperative_uav_holds(tmp_path, capsys):
    text = (EXAMPLES_DIR / "fig7.toml").read_text().replace("course_deg = 315", "course_deg = 315\ncooperative = false")
    (tmp_path / "one.toml").write_text(text)
    code, out = _analytic_json(tmp_path / "one.toml", capsys)
    assert code == 0 and out["status"] == "optimal"
    held = out["manoeuvres"][1]
    assert held["course_deg"] == 315.0 and held["speed"] == pytest.approx(20 * 0.514444, rel=1e-5)


def test_analytic_with_nobody_free_is_exit_1(tmp_path, capsys):
    text = (EXAMPLES_DIR / "fig7.toml").read_text().replace("course_deg = 315", "course_deg = 315\ncooperative = false")
    text = text.replace("course_deg = 45", "course_deg = 45\ncooperative = false")
    (tmp_path / "stuck.toml").write_text(text)
    code, out = _analytic_json(tmp_path / "stuck.toml", capsys)
    assert code == 1 and out["status"] == "infeasible" and out["reason"]
    assert [m["course_deg"] for m in out["manoeuvres"]] == [45.0, 315.0]


def test_analytic_passes_forbidden_sectors_through(tmp_path, capsys):
    # UAV1's unrestricted evasion course 52.11° is forbidden
    text = (EXAMPLES_DIR / "fig7.toml").read_text() + '\n[[sector]]\nuav = "UAV1"\nfrom_deg = 50\nto_deg = 60\n'
    (tmp_path / "sector.toml").write_text(text)
    code, out = _analytic_json(tmp_path / "sector.toml", capsys)
    assert code == 0 and out["status"] == "optimal"
    assert not 50.0 + 1e-6 < out["manoeuvres"][0]["course_deg"] < 60.0 - 1e-6
    assert out["separations"][0]["distance"] >= 1852 * (1 - 1e-9)


def test_solve_plot_png_and_folder(tmp_path, capsys):
    assert main(["solve", str(EXAMPLES_DIR / "fig8.toml"), "--plot", str(tmp_path / "one.png")]) == 0
    assert (tmp_path / "one.png").stat().st_size > 5000
    assert main(["solve", str(EXAMPLES_DIR / "fig8.toml"), "--plot", str(tmp_path / "figs")]) == 0
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["fig8_bands.png", "fig8_separation.png", "fig8_trajectories.png"]


def test_areas_writes_the_areas_and_the_bands(tmp_path, capsys):
    assert main(["areas", str(EXAMPLES_DIR / "three_uav.toml"), "--plot", str(tmp_path / "a.png"),
                 "--pair", "UAV1", "UAV2"]) == 0
    assert (tmp_path / "a.png").stat().st_size > 5000 and (tmp_path / "a_bands.png").stat().st_size > 5000
    assert "pair UAV1-UAV2" in capsys.readouterr().out


def test_areas_needs_a_plot(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["areas", str(EXAMPLES_DIR / "fig7.toml")])
    assert exc.value.code == 2


def test_malformed_file_is_exit_2_naming_file_field_value(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((EXAMPLES_DIR / "fig7.toml").read_text().replace('unit = "kn"', 'unit = "mph"', 1))
    assert main(["solve", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "uav[0].speed.unit" in err and "'mph'" in err


def test_unknown_pair_name_is_exit_2(capsys):
    assert main(["areas", str(EXAMPLES_DIR / "fig7.toml"), "--plot", "x.png", "--pair", "UAV1", "Nobody"]) == 2
    assert "Nobody" in capsys.readouterr().err


def test_missing_file_is_exit_2(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "none.toml")]) == 2
    assert "none.toml" in capsys.readouterr().err


def test_no_manoeuvre_is_exit_1(tmp_path, capsys):
    # neither UAV may manoeuvre: the status is not a solution, and the exit code says so
    text = (EXAMPLES_DIR / "fig7.toml").read_text().replace("course_deg = 315", "course_deg = 315\ncooperative = false")
    text = text.replace("course_deg = 45", "course_deg = 45\ncooperative = false")
    (tmp_path / "stuck.toml").write_text(text)
    assert main(["solve", str(tmp_path / "stuck.toml")]) == 1
    assert "status optimal" not in capsys.readouterr().out


def test_study_options_are_exclusive(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "s.toml", "--out", "d", "--workers", "2", "--scheduler", "tcp://h:1"])
    assert exc.value.code == 2


def test_study_is_passed_to_study_main(monkeypatch, tmp_path):
    import types

    calls = []
    fake = types.ModuleType("deconflict_opt.study")
    fake.study_main = lambda path, out_dir, workers=None, scheduler=None: calls.append(
        (path, out_dir, workers, scheduler)) or 0
    monkeypatch.setitem(sys.modules, "deconflict_opt.study", fake)
    assert main(["study", "s.toml", "--out", str(tmp_path), "--workers", "3"]) == 0
    assert calls == [(Path("s.toml"), tmp_path, 3, None)]


def test_areas_pair_must_be_two_uavs(tmp_path, capsys):
    assert main(["areas", str(EXAMPLES_DIR / "fig7.toml"), "--plot", str(tmp_path / "a.png"),
                 "--pair", "UAV1", "UAV1"]) == 2
    assert "two different UAVs" in capsys.readouterr().err


@pytest.mark.slow
def test_json_of_an_infeasible_encounter_with_a_zone(tmp_path, capsys):
    import json

    from test_scenario import FULL  # B may not manoeuvre and flies into the zone

    (tmp_path / "full.toml").write_text(FULL)
    assert main(["solve", str(tmp_path / "full.toml"), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)  # valid JSON: no Infinity / NaN
    assert out["status"] == "infeasible" and not out["verified"]
    assert [(z["uav"], z["zone"]) for z in out["zones"]] == [("A", "tower"), ("B", "tower"), ("C", "tower")]
    # the continuation's manoeuvre, flown by the vehicles' dynamics: A and C return, B (non-cooperative) holds
    assert [m["return_time"] is None for m in out["manoeuvres"]] == [False, True, False]
    assert "keeps" in out["reason"]


def test_a_uav_that_keeps_its_speed_shows_no_braking_and_no_negative_zero(capsys):
    # Figure 9: UAV2's dynamic optimum ends on a braking law at its programme speed, with a time loss and
    # offset of -0.0 (and UAV1's offset -3e-29 m): they printed "active", "-0.00 s" and "-0.0 m"
    assert main(["solve", str(EXAMPLES_DIR / "fig9.toml")]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith("UAV")}
    assert "22.00 → 22.00" in rows["UAV2"] and " none " in rows["UAV2"], rows["UAV2"]
    assert "-0.0" not in out, out


# ------------------------------------------------------------ ordinary errors: a message, not a traceback

def _study_file(tmp_path, monkeypatch, edit=("", "")):
    """A small study file beside its encounter, and the list of the samples solved from now on."""
    from test_study import STUDY_FILE, _counting, _files

    return _files(tmp_path, STUDY_FILE.replace(*edit) if edit[0] else STUDY_FILE), _counting(monkeypatch)


def test_study_out_that_is_a_file_is_exit_2(tmp_path, monkeypatch, capsys):
    path, solved = _study_file(tmp_path, monkeypatch)
    (tmp_path / "taken").write_text("not a folder")
    assert main(["study", str(path), "--out", str(tmp_path / "taken")]) == 2  # was a FileExistsError traceback
    err = capsys.readouterr().err
    assert err.startswith(f"deconflict study: error: out_dir: '{tmp_path / 'taken'}' is a file, not a folder")
    assert solved == []


def test_study_scheduler_that_is_no_address_is_exit_2(tmp_path, monkeypatch, capsys):
    path, solved = _study_file(tmp_path, monkeypatch)
    assert main(["study", str(path), "--out", str(tmp_path / "out"), "--scheduler", "nonsense"]) == 2
    err = capsys.readouterr().err  # was distributed's ValueError traceback
    assert err.startswith("deconflict study: error: scheduler 'nonsense': cannot connect: "), err
    assert solved == []


def test_study_outputs_typo_is_refused_before_any_solve(tmp_path, monkeypatch, capsys):
    # (the study file is validated whole when it is read: checked here through the command line)
    path, solved = _study_file(tmp_path, monkeypatch, ('outputs = ["objective"]', 'outputs = ["objectiv"]'))
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"deconflict study: error: {path}: study.outputs: ") and "'objectiv'" in err
    assert solved == [] and not (tmp_path / "out").exists()


def _no_solve(monkeypatch) -> list:
    """Record solves instead of running them: an error must come before any."""
    import deconflict_opt.optimiser

    calls = []
    monkeypatch.setattr(deconflict_opt.optimiser, "solve", lambda *a, **k: calls.append(a) or pytest.fail("solved"))
    return calls


@pytest.mark.parametrize("plot, message", [
    ("/proc/x.png", "--plot '/proc/x.png': cannot write in the folder '/proc': "),  # was only after the solve
    ("out.txt", "--plot 'out.txt': unknown figure format '.txt'; expected one of "),
])
def test_solve_plot_target_is_checked_before_the_solve(plot, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    calls = _no_solve(monkeypatch)
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--plot", plot]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"deconflict solve: error: {message}"), err
    assert calls == [] and list(tmp_path.iterdir()) == []


def test_solve_animate_writes_a_gif_and_says_so(tmp_path, capsys):
    from PIL import Image

    path = tmp_path / "fig7.gif"
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--animate", str(path), "--frames", "3"]) == 0
    assert capsys.readouterr().out.rstrip().endswith(f"wrote {path}")
    with Image.open(path) as gif:
        assert gif.n_frames == 3
    # with --json the report is the JSON alone: the file written is said on standard error
    html = tmp_path / "fig7.html"
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--json", "--animate", str(html), "--frames", "2"]) == 0
    out, err = capsys.readouterr()
    assert f"wrote {html}" in err and f"wrote {html}" not in out
    assert html.read_text(encoding="utf-8").count("data:image/png;base64") == 2


@pytest.mark.parametrize("args, message", [
    (["--animate", "out.avi"], "--animate 'out.avi': unknown animation format '.avi'; expected one of .gif, .mp4, .html"),
    (["--animate", "/proc/x.gif"], "--animate '/proc/x.gif': cannot write in the folder '/proc': "),
    (["--animate", "out.mp4"], "--animate 'out.mp4': writing .mp4 needs ffmpeg, which is not on the PATH"),
    (["--animate", "out.gif", "--method", "analytic"], "--animate draws the optimiser's resolution"),
    (["--frames", "5"], "--frames is the number of frames of --animate, which is not given"),
])
def test_solve_animate_is_checked_before_the_solve(args, message, tmp_path, monkeypatch, capsys):
    from matplotlib.animation import FFMpegWriter

    import deconflict_opt.analytic

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(FFMpegWriter, "isAvailable", classmethod(lambda cls: False))  # (as on a machine without it)
    monkeypatch.setattr(deconflict_opt.analytic, "resolve_analytic", lambda *a, **k: pytest.fail("solved"))
    calls = _no_solve(monkeypatch)
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"deconflict solve: error: {message}"), err
    assert calls == [] and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("frames", ["1", "x", "2.5"])
def test_solve_frames_must_be_an_integer_of_two_or_more(frames, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--animate", "a.gif", "--frames", frames])
    assert exc.value.code == 2 and f"--frames: must be an integer >= 2, got {frames!r}" in capsys.readouterr().err


def test_solve_plot_svg_is_one_svg_file(tmp_path, capsys):
    # a path with a suffix is a file in that format: it was a folder of PNGs named out.svg
    assert main(["solve", str(EXAMPLES_DIR / "fig8.toml"), "--plot", str(tmp_path / "out.svg")]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["out.svg"] and (tmp_path / "out.svg").is_file()
    assert (tmp_path / "out.svg").read_text().lstrip().startswith("<?xml") and "<svg" in (tmp_path / "out.svg").read_text()


def test_areas_writes_its_figures_beside_an_svg_file(tmp_path, capsys):
    assert main(["areas", str(EXAMPLES_DIR / "three_uav.toml"), "--plot", str(tmp_path / "a.svg")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.svg", "a_bands.svg"]


def test_validate_is_not_a_command_and_the_working_directory_is_not_imported(tmp_path, monkeypatch, capsys):
    # `deconflict validate` put the working directory on sys.path and ran its validation/ package
    (tmp_path / "validation").mkdir()
    (tmp_path / "validation" / "__init__.py").write_text("")
    (tmp_path / "validation" / "paper.py").write_text(
        "import pathlib\npathlib.Path('ran').write_text('yes')\ndef main(argv=None):\n    return 0\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    with pytest.raises(SystemExit) as exc:
        main(["validate"])
    assert exc.value.code == 2 and "invalid choice: 'validate'" in capsys.readouterr().err
    assert not (tmp_path / "ran").exists() and str(tmp_path) not in sys.path


def test_a_reader_that_stops_gets_no_traceback(tmp_path):
    # `deconflict ... | head`: the reader closes the pipe before the output is written
    import os

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    child = subprocess.Popen([sys.executable, "-m", "deconflict_opt.cli", "example", "fig7"], cwd=tmp_path, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    child.stdout.close()  # before the child has even started Python: every write of it meets a closed pipe
    err = child.stderr.read().decode()
    assert child.wait(timeout=60) == 141 and err == "", err


# ------------------------------------------------------------ output for many UAVs

def _many_file(tmp_path, n: int) -> Path:
    from test_figures import many_uavs

    from deconflict_opt.scenario import Scenario, dump

    dump(Scenario(f"many{n}", "", many_uavs(n)), tmp_path / f"many{n}.toml")
    return tmp_path / f"many{n}.toml"


def test_solve_of_50_uavs_prints_a_summary_first_and_the_close_pairs(tmp_path, capsys):
    from deconflict_opt import solve
    from deconflict_opt.scenario import load_encounter
    from deconflict_opt.summary import close_pairs

    path = _many_file(tmp_path, 50)
    assert main(["solve", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) < 80, len(lines)  # was 1284: every one of the 1225 pairs
    head = "\n".join(lines[:8])
    for part in ("status optimal", "verified by independent simulation: yes",
                 "= Σ over the UAVs of (course change in rad)² + (speed change / programme speed)² (dimensionless)",
                 "smallest separation 1.000000 mi: UAV1-UAV2 at ", "manoeuvring: UAV1, UAV2, "):
        assert part in head, (part, head)
    res = solve(load_encounter(path))
    close = close_pairs(res.separations, res.encounter.d_min, 1.5)
    assert 0 < len(close) < 10
    assert f"pairs within 1.5 d_min (1.500 mi): {len(close)} of 1225; every pair in --json" in lines
    listed = [line.split()[0] for line in lines if line.startswith("U") and "-U" in line.split()[0]]
    assert listed == [f"{s.first}-{s.second}" for s in close]


def test_solve_json_has_a_version_a_summary_and_every_pair(tmp_path, capsys):
    import json

    assert main(["solve", str(_many_file(tmp_path, 20)), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["schema_version"] == 1 and len(out["separations"]) == 190
    nearest = min(out["separations"], key=lambda s: s["distance"])
    assert out["smallest_separation"] == {k: nearest[k] for k in ("first", "second", "distance", "time")}
    moved = [m["uav"] for m in out["manoeuvres"] if abs(m["course_change_deg"]) > 0.01
             or abs(m["speed"] - (20 if m["uav"] == "UAV2" else 15) * 0.514444) > 0.01 * 0.514444]
    assert out["manoeuvring"] == moved and {"UAV1", "UAV2"} <= set(moved)


def test_pairs_within_sets_the_listed_pairs(capsys):
    assert main(["solve", str(EXAMPLES_DIR / "three_uav.toml"), "--method", "analytic", "--pairs-within", "1.2"]) == 1
    out = capsys.readouterr().out
    assert "pairs within 1.2 d_min (1.200 mi): 2 of 3; every pair in --json" in out
    assert "UAV1-UAV3: D_min 1.000 mi" in out and "UAV2-UAV3" not in out  # 1.412 mi


@pytest.mark.parametrize("factor", ["0", "-1", "nan", "lots"])
def test_pairs_within_must_be_positive(factor, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--pairs-within", factor])
    assert exc.value.code == 2 and "--pairs-within: must be a number > 0" in capsys.readouterr().err


def test_json_format_is_documented():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "json_format.md").read_text(encoding="utf-8")
    from deconflict_opt.cli import JSON_SCHEMA_VERSION, _analytic_json, _solve_json  # noqa: F401

    assert f"now **{JSON_SCHEMA_VERSION}**" in doc
    for field in ("schema_version", "smallest_separation", "manoeuvring", "separations", "flown", "return_time",
                  "acceptable", "pair", "origin", "position", "onset"):
        assert f"`{field}`" in doc, field


# ------------------------------------------------------------ geography and BlueSky

def test_solve_reports_latitude_and_longitude_with_geography(capsys):
    assert main(["solve", str(EXAMPLES_DIR / "delft_pair.toml")]) == 0
    out = capsys.readouterr().out
    assert "positions (WGS84 lat, lon in degrees; local frame origin 52.0000000, 4.3600000, 120 m)" in out
    assert "52.0000000, 4.3578159" in out and "52.0000000, 4.3621841" in out
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml")]) == 0
    assert "WGS84" not in capsys.readouterr().out


@pytest.mark.parametrize("method", ["ipopt", "analytic"])
def test_solve_json_has_the_origin_and_positions(method, capsys):
    import json

    from deconflict_opt.geography import GeoPoint, LocalFrame

    assert main(["solve", str(EXAMPLES_DIR / "delft_pair.toml"), "--method", method, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["schema_version"] == 1 and out["origin"] == {"lat_deg": 52.0, "lon_deg": 4.36, "alt_m": 120.0}
    frame = LocalFrame(GeoPoint(52.0, 4.36, 120.0))
    for m, east in zip(out["manoeuvres"], (-150.0, 150.0)):
        start = m["position"]["start"]
        local = frame.to_local(GeoPoint(start["lat_deg"], start["lon_deg"], 120.0))
        assert (local.east, local.north) == pytest.approx((east, 0.0), abs=1e-6)
        assert m["position"]["onset"] == start and m["position"]["return"] is None  # instantaneous, held
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--method", method, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["origin"] is None and all(m["position"] is None for m in out["manoeuvres"])


def test_export_scn_and_solve_it_again(tmp_path, capsys):
    from deconflict_opt.bluesky import load_scn
    from deconflict_opt.scenario import load_scenario

    out_scn = tmp_path / "delft.scn"
    assert main(["solve", str(EXAMPLES_DIR / "delft_pair.toml"), "--export-scn", str(out_scn)]) == 0
    assert f"wrote {out_scn}" in capsys.readouterr().out
    text = out_scn.read_text(encoding="utf-8")
    assert text.count(">CRE ") == 2 and ">HDG UAV1," in text and ">HDG UAV2," in text
    original = load_scenario(EXAMPLES_DIR / "delft_pair.toml")
    back = load_scn(out_scn, 50.0, origin=original.frame.origin)
    for u, v in zip(original.encounter.uavs, back.encounter.uavs):
        assert math.hypot(u.x - v.x, u.y - v.y) < 1e-6
    assert main(["solve", str(out_scn), "--d-min", "50", "--method", "analytic"]) == 0
    assert "positions (WGS84" in capsys.readouterr().out


def test_export_scn_without_geography_places_the_origin_at_0_0(tmp_path, capsys):
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--method", "analytic", "--export-scn",
                 str(tmp_path / "f.scn")]) == 0
    assert "origin is placed at 0°N 0°E" in capsys.readouterr().err
    assert ">HDG UAV1,52.1" in (tmp_path / "f.scn").read_text(encoding="utf-8")


def test_export_scn_is_not_written_without_a_manoeuvre(tmp_path, capsys):
    assert main(["solve", str(EXAMPLES_DIR / "three_uav.toml"), "--method", "analytic", "--export-scn",
                 str(tmp_path / "t.scn")]) == 1
    assert "not written: status infeasible" in capsys.readouterr().err and not (tmp_path / "t.scn").exists()


@pytest.mark.parametrize("args, message", [
    (["--d-min", "50"], "--d-min is for BlueSky scenarios (.scn)"),
    (["--vehicle", "paper"], "--vehicle is for BlueSky scenarios (.scn)"),
    (["--export-scn", "/proc/x.scn"], "--export-scn: cannot write in the folder '/proc'"),
])
def test_bluesky_options_are_checked_before_the_solve(args, message, capsys):
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), *args]) == 2
    assert message in capsys.readouterr().err


def test_a_scn_needs_d_min(tmp_path, capsys):
    path = tmp_path / "p.scn"
    path.write_text("00:00:00.00>CRE A,M600,52,4.36,90,400,20\n00:00:00.00>CRE B,M600,52,4.37,270,400,20\n",
                    encoding="utf-8")
    assert main(["solve", str(path)]) == 2
    assert "a BlueSky scenario carries no separation: give --d-min METRES" in capsys.readouterr().err
    assert main(["solve", str(path), "--d-min", "100", "--vehicle", "jumbo"]) == 2
    assert "unknown vehicle name 'jumbo'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["solve", str(path), "--d-min", "-1"])
    assert "--d-min: must be a distance > 0 in metres" in capsys.readouterr().err
    assert main(["solve", str(path), "--d-min", "100", "--method", "analytic"]) == 0


# ------------------------------------------------------------ long solves: progress, time limit, Ctrl-C

def _solve_child(tmp_path, *args: str) -> subprocess.Popen:
    """``deconflict solve`` of the paper's Figure 9 (a dynamic solve of several seconds) in a child."""
    import os

    from signals import interruptible

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    return subprocess.Popen([sys.executable, "-m", "deconflict_opt.cli", "solve", str(EXAMPLES_DIR / "fig9.toml"),
                             *args], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=interruptible)


def test_ctrl_c_ends_a_solve_with_its_best_answer_marked_interrupted(tmp_path):
    child = _solve_child(tmp_path)
    line = child.stderr.readline()  # the first progress line: the solve is past its first second
    assert "NLP solves" in line, line
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=300)
    assert child.returncode == 130, err
    assert "status interrupted: cut short by a request to stop" in out
    assert "Traceback" not in err and "interrupted: finishing the NLP solve under way" in err


def test_progress_is_reported_on_stderr_unless_quiet(tmp_path):
    child = _solve_child(tmp_path, "--time-limit", "4")
    out, err = child.communicate(timeout=300)
    assert "NLP solves, best objective" in err
    assert "status time_limit: cut short by the time limit of 4 s" in out or "status optimal" in out
    assert child.returncode in (0, 1, 3)
    quiet = _solve_child(tmp_path, "--time-limit", "2", "--quiet")
    out, err = quiet.communicate(timeout=300)
    assert "NLP solves" not in err


@pytest.mark.parametrize("value", ["0", "-3", "soon", "inf"])
def test_a_bad_time_limit_is_refused_before_solving(value, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--time-limit", value])
    assert stop.value.code == 2
    assert "--time-limit: must be a duration > 0 in seconds" in capsys.readouterr().err


def test_tol_and_max_iter_reach_the_solver(capsys):
    fig7 = str(EXAMPLES_DIR / "fig7.toml")
    assert main(["solve", fig7, "--tol", "1e-3", "--quiet"]) == 0
    assert "status optimal" in capsys.readouterr().out
    assert main(["solve", fig7, "--max-iter", "1", "--quiet"]) == 1
    assert "status iteration_limit: every NLP solve" in capsys.readouterr().out


@pytest.mark.parametrize(("flag", "value", "words"), [
    ("--tol", "0", "--tol: must be a number > 0, got '0'"), ("--tol", "nan", "--tol: must be a number > 0"),
    ("--max-iter", "0", "--max-iter: must be an integer >= 1, got '0'"),
    ("--max-iter", "2.5", "--max-iter: must be an integer >= 1, got '2.5'")])
def test_bad_solver_options_are_refused_before_solving(flag, value, words, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["solve", str(EXAMPLES_DIR / "fig7.toml"), flag, value])
    assert stop.value.code == 2
    assert words in capsys.readouterr().err


def test_solver_options_are_refused_with_the_analytic_method(capsys):
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--method", "analytic", "--max-iter", "5"]) == 2
    assert "--max-iter: options of the NLP methods, not of --method analytic" in capsys.readouterr().err


def test_the_report_says_whether_every_discrete_choice_was_solved(capsys):
    """Figure 9 (two 'paper' UAVs that may only change speed): 2 sides x 2 braking laws each = 8
    combinations, every one solved; the instantaneous Figure 7 reports none (null)."""
    import json

    assert main(["solve", str(EXAMPLES_DIR / "fig9.toml"), "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["discrete_choices"] == {"combinations": 8, "every_one_solved": True}
    assert main(["solve", str(EXAMPLES_DIR / "fig9.toml"), "--quiet", "--every-choice"]) == 0
    assert "discrete choices: every one of the 8 combinations" in capsys.readouterr().out
    assert main(["solve", str(EXAMPLES_DIR / "fig7.toml"), "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["discrete_choices"] is None
