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


def test_figures_refuse_wrong_inputs():
    with pytest.raises(TypeError, match="Pair"):
        figures.figure7("fig7")
    with pytest.raises(TypeError, match="Encounter"):
        figures.bands_figure(FIG7)
