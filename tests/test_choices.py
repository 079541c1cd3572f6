"""The discrete choices' enums (:mod:`deconflict_opt.optimiser.choices`) and where the search uses them."""

import pytest

from deconflict_opt import UAV, Encounter, Limits, Vehicle, Weights
from deconflict_opt.optimiser.choices import Side, TurnDirection
from deconflict_opt.optimiser.problem import Problem


def test_a_side_knows_its_other_and_its_sign_and_reads_as_the_analytic_number():
    assert Side.FIRST.other is Side.SECOND and Side.SECOND.other is Side.FIRST
    assert (Side.FIRST.sign, Side.SECOND.sign) == (1.0, -1.0)
    assert repr((Side.FIRST, Side.SECOND)) == "(1, 2)" and f"side {Side.SECOND}" == "side 2"
    assert Side(2) is Side.SECOND and (Side.FIRST, Side.SECOND) == (1, 2)


@pytest.mark.parametrize("theta, direction", [(-0.3, TurnDirection.LEFT), (-1e-300, TurnDirection.LEFT),
                                              (0.0, TurnDirection.RIGHT), (0.3, TurnDirection.RIGHT)])
def test_the_turn_direction_is_the_sign_of_the_course_change(theta, direction):
    assert TurnDirection.of(theta) is direction and direction.label == direction.name.lower()


def test_the_problem_gives_each_row_a_side_member():
    ideal = Vehicle.ideal(0.0, 15.0)
    enc = Encounter((UAV("A", -500.0, 0.0, 90.0, 10.0, ideal), UAV("B", 0.0, -500.0, 0.0, 10.0, ideal)), d_min=50.0)
    sides = Problem(enc, Weights(), Limits()).sides_at([0.0, 0.0], [10.0, 10.0])
    assert len(sides) == 1 and all(isinstance(s, Side) for s in sides)
