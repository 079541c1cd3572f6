"""Every figure renders to a PNG that is not blank."""

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
import pytest  # noqa: E402

from deconflict_opt import Encounter, Vehicle, figures, solve  # noqa: E402
from deconflict_opt.cli import EXAMPLES  # noqa: E402
from deconflict_opt.scenario import load_encounter  # noqa: E402
from deconflict_opt.units import KNOT  # noqa: E402

FIG7, FIG8 = EXAMPLES["fig7"][1], EXAMPLES["fig8"][1]
THREE = Path(__file__).resolve().parents[1] / "examples" / "three_uav.toml"


@pytest.fixture(scope="module")
def resolution():
    enc = load_encounter(THREE)  # instantaneous model: quick
    return solve(Encounter(tuple(replace(u, vehicle=Vehicle.ideal()) for u in enc.uavs), enc.d_min))


def _paper_figures():
    return {
        "courses": lambda: figures.dangerous_courses_figure(
            {"V1 < V2": FIG7, "V1 = V2": replace(FIG7, speed1=FIG7.speed2), "V1 > V2": replace(FIG7, speed1=25 * KNOT)}),
        "figure7": lambda: figures.figure7(FIG7),
        "speeds": lambda: figures.dangerous_speeds_figure(FIG8),
        "omega_kv": lambda: figures.omega_kv_figure(FIG7),
        "braking": lambda: figures.braking_figure(Vehicle.load("paper").braking, 17 * KNOT, 6.5 * KNOT),
        "bands": lambda: figures.bands_figure(load_encounter(THREE)),
        "areas": lambda: figures.areas_figure(FIG7),
    }


def _check_png(path: Path) -> None:
    assert path.stat().st_size > 5000
    image = mpimg.imread(path)[..., :3]
    assert image.shape[0] > 100 and image.shape[1] > 200
    assert float(np.var(image)) > 1e-3, "blank image"
    # the dangerous colour is drawn (areas and bands), or at least several distinct colours (curves)
    assert len(np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 20


@pytest.mark.parametrize("name", sorted(_paper_figures()))
def test_paper_figure_renders(name, tmp_path):
    fig = _paper_figures()[name]()
    fig.savefig(tmp_path / f"{name}.png", dpi=60)
    _check_png(tmp_path / f"{name}.png")


@pytest.mark.parametrize("name", ["trajectories_figure", "separation_figure", "resolution_figure"])
def test_resolution_figure_renders(name, resolution, tmp_path):
    getattr(figures, name)(resolution).savefig(tmp_path / "r.png", dpi=60)
    _check_png(tmp_path / "r.png")


def test_areas_are_drawn_where_the_area_is():
    # S_D of Figure 7 is shaded at the initial point (dangerous) and not at (K1, K2) = (0, 90) (safe)
    fig = figures.dangerous_courses_figure({"fig7": FIG7})
    ax = fig.axes[0]
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    image = np.asarray(canvas.buffer_rgba())[..., :3].astype(int)
    height = image.shape[0]

    def pixel(k1, k2):
        x, y = ax.transData.transform((k1, k2))
        return image[int(round(height - y)), int(round(x))]

    from deconflict_opt.analytic import closest_approach

    inside, outside = (100.0, 280.0), (10.0, 90.0)
    assert closest_approach(FIG7.with_motion(*inside[:1], None, inside[1])).distance < FIG7.d_min
    assert closest_approach(FIG7.with_motion(*outside[:1], None, outside[1])).distance > FIG7.d_min
    pink, white = pixel(*inside), pixel(*outside)
    assert pink[0] > pink[1] + 40 and tuple(white) == (255, 255, 255)


def _drawn_course_arcs(ax, row: int):
    """The courses shaded in one row of the course-band axes, as a canonical arc set."""
    from deconflict_opt.angles import normalize_arcs

    spans = [(float(p.vertices[:, 0].min()), float(p.vertices[:, 0].max()))
             for c in ax.collections for p in c.get_paths() if abs(p.vertices[:, 1].mean() - row) < 0.5]
    return normalize_arcs(spans)


def test_a_course_band_through_north_is_drawn_as_that_arc():
    # Figure 7: UAV1's band is [324.54°, 74.40°] (through north), as `deconflict example fig7` prints it;
    # the figure once shaded the courses between 74° and 325° instead: the safe ones
    from deconflict_opt.analytic import closest_approach, course_bands

    enc = load_encounter(Path(__file__).resolve().parents[1] / "examples" / "fig7.toml")
    pair = enc.pair()
    ax = figures.bands_figure(enc).axes[0]
    for row, uav in enumerate((1, 2)):
        drawn = _drawn_course_arcs(ax, row)
        assert np.allclose(drawn, course_bands(pair, uav), atol=1e-9), (uav, drawn)
    assert course_bands(pair, 1)[0][0] > course_bands(pair, 1)[0][1]  # the case in point: it wraps
    # and independently of course_bands: the shaded courses are those with D_min < d_min
    lo, hi = _drawn_course_arcs(ax, 0)[0]
    for k in np.arange(0.0, 360.0, 0.5):
        if min(abs(k - lo), abs(k - hi)) > 0.1:
            shaded = k >= lo or k <= hi
            assert shaded == (closest_approach(pair.with_motion(course1_deg=k)).distance < pair.d_min), k


def test_figures_refuse_wrong_inputs():
    with pytest.raises(TypeError, match="Pair"):
        figures.figure7("fig7")
    with pytest.raises(TypeError, match="Encounter"):
        figures.bands_figure(FIG7)


def many_uavs(n: int) -> Encounter:
    """Figure 7's pair (UAV1, UAV2) and n - 2 UAVs U02, U03, ... flying north in rows 4 mi apart, south of it
    (ideal vehicles)."""
    from deconflict_opt import UAV
    from deconflict_opt.units import NMI

    pair = load_encounter(Path(__file__).resolve().parents[1] / "examples" / "fig7.toml")
    rows = tuple(UAV(f"U{i:02d}", (4 * (i % 10) - 20) * NMI, (-8 - 4 * (i // 10)) * NMI, 0.0, 15 * KNOT, Vehicle.ideal())
                 for i in range(2, n))
    return Encounter(pair.uavs + rows, pair.d_min)


@pytest.fixture(scope="module")
def fifty():
    return solve(many_uavs(50))


@pytest.mark.parametrize("name", ["trajectories_figure", "separation_figure", "resolution_figure"])
def test_legends_stay_readable_for_50_uavs(name, fifty, tmp_path):
    # every UAV and all 1225 pairs were legend entries, and the layout collapsed (a warning)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = getattr(figures, name)(fifty)
        fig.savefig(tmp_path / "r.png", dpi=60)
    for ax in fig.axes:
        entries = [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(entries) <= figures.LEGEND_MAX, entries
    _check_png(tmp_path / "r.png")


def test_crowded_figures_label_what_matters(fifty):
    from deconflict_opt.summary import close_pairs, summarise

    track, sep = figures.resolution_figure(fifty).axes
    labels = [t.get_text() for t in track.get_legend().get_texts()]
    moving = summarise(fifty).manoeuvring
    assert 0 < len(moving) < 12 and labels == [*moving, f"holding ({50 - len(moving)} UAVs)"]
    close = close_pairs(fifty.separations, fifty.encounter.d_min)
    assert [t.get_text() for t in sep.get_legend().get_texts()] == [f"{s.first}-{s.second}" for s in close] + ["permitted"]
    # the time axis covers the close pairs' approaches, not the hours of a far, nearly parallel pair
    assert max(s.time for s in fifty.separations) > 10 * sep.get_xlim()[1] > 10 * max(s.time for s in close)


def test_bands_of_50_uavs_fit_a_page():
    fig = figures.bands_figure(many_uavs(50))
    assert fig.get_figheight() <= 14 and len(fig.axes[0].get_yticklabels()) == 50
