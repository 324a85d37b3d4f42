"""The clearance between two cars' rectangles, on pairs worked out by hand.

Sizes other than the study's and other than 2 m (where x and x / 2 * 2 agree), cars of
unequal size, turned by 90 and 45 degrees, far down the road, and the run minimum's
pruning on rows built so that a wrong bound drops the row that holds it.
"""

import math
import warnings

import numpy as np
import pytest

from testbench.assembly.clearance import (
    min_car_clearance, min_rectangle_clearance, rectangle_clearance, rectangle_corners)


def _rect(x, y, heading=0.0, length=4.0, width=2.0):
    return rectangle_corners(np.array([float(x)]), np.array([float(y)]),
                             np.array([float(heading)]), length, width)


def _rects(rows, length, width):
    """Rectangles of one size from (x, y, heading) rows."""
    x, y, heading = (np.array(c, dtype=float) for c in zip(*rows))
    return rectangle_corners(x, y, heading, length, width)


def test_corners_of_a_5_by_1_car_straight_turned_and_reversed():
    # counter-clockwise from the front left: (l/2, w/2), (-l/2, w/2), (-l/2, -w/2), (l/2, -w/2)
    assert _rect(3, 4, 0.0, 5.0, 1.0)[0].tolist() == [[5.5, 4.5], [0.5, 4.5], [0.5, 3.5],
                                                      [5.5, 3.5]]
    # turned 90 degrees: the front points up (+y), the left side to -x
    np.testing.assert_allclose(_rect(3, 4, math.pi / 2, 5.0, 1.0)[0],
                               [[2.5, 6.5], [2.5, 1.5], [3.5, 1.5], [3.5, 6.5]], rtol=0,
                               atol=1e-15)
    np.testing.assert_allclose(_rect(3, 4, math.pi, 5.0, 1.0)[0],
                               [[0.5, 3.5], [5.5, 3.5], [5.5, 4.5], [0.5, 4.5]], rtol=0,
                               atol=1e-15)


# a: 4 x 2 at the origin (x in [-2, 2], y in [-1, 1]); b: the other car, of its own size
PAIRS = [
    # (b's x, y, heading, length, width), the clearance by hand
    ((0, 6, 0, 10, 3), 4.5 - 1.0),  # a wide long car beside: b's bottom edge at y = 4.5
    ((12, 0, 0, 10, 3), 7.0 - 2.0),  # ahead: b's rear at x = 7
    ((-12, 0, 0, 10, 3), 7.0 - 2.0),  # behind
    ((12, 6, 0, 10, 3), math.hypot(5.0, 3.5)),  # diagonal: corner (2, 1) to corner (7, 4.5)
    ((0, 5, math.pi / 2, 5, 1), 2.5 - 1.0),  # turned across: it spans y in [2.5, 7.5]
    ((0, 1.5 + math.sqrt(2), math.pi / 4, 2, 2), 0.5),  # a 2 x 2 diamond's vertex above a
    ((1.5, 0.5, 0, 10, 3), 0.0),  # overlapping
    ((0.5, 0.25, 0, 1, 0.5), 0.0),  # inside a: no edge crosses, still a collision
    ((2.0 + 1.5, 0, 0, 3, 3), 0.0),  # touching edge to edge
]


@pytest.mark.parametrize("other, expected", PAIRS)
def test_clearance_of_cars_of_unequal_size_by_hand(other, expected):
    x, y, heading, length, width = other
    a, b = _rect(0, 0), _rect(x, y, heading, length, width)
    assert rectangle_clearance(a, b)[0] == pytest.approx(expected, abs=1e-12)
    assert rectangle_clearance(b, a)[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("degrees", [30.0, -30.0, 60.0, 120.0])
def test_clearance_of_two_cars_turned_alike_side_by_side(degrees):
    # both turned by the same angle, 0.6 m apart along their common normal: the separating
    # axis is that normal, not the x or y axis (nor its mirror image, except at 45 degrees)
    heading = math.radians(degrees)
    normal = np.array([-math.sin(heading), math.cos(heading)])
    centre = (2.0 + 0.6) * normal  # half width 1 + half width 1 + 0.6 between them
    a = _rect(0, 0, heading, 4.0, 2.0)
    b = _rect(centre[0], centre[1], heading, 4.0, 2.0)
    assert rectangle_clearance(a, b)[0] == pytest.approx(0.6, abs=1e-12)
    assert rectangle_clearance(b, a)[0] == pytest.approx(0.6, abs=1e-12)


def test_clearance_far_down_the_road_is_the_gap_itself():
    # 1e6 m out every coordinate is a multiple of 2^-33: the gaps below are exact
    a = _rects([(1e6, 0, 0), (1e6, 0, 0), (-1e6, 3, 0)], 4.0, 2.0)
    b = _rects([(1e6 + 10, 0, 0), (1e6, 5.5, 0), (-1e6 - 4.5, 3.5, 0)], 4.0, 2.0)
    assert rectangle_clearance(a, b).tolist() == [6.0, 3.5, 0.5]


def test_many_pairs_at_once_each_their_own_unequal_sizes_far_apart():
    big = [(other, e) for other, e in PAIRS if other[3:] == (10, 3)]
    # all these pairs at once, 500 km down the road
    a = _rects([(5e5, 0, 0)] * len(big), 4.0, 2.0)
    b = _rects([(x + 5e5, y, h) for (x, y, h, _, _), _ in big], 10.0, 3.0)
    np.testing.assert_allclose(rectangle_clearance(a, b), [e for _, e in big], rtol=0,
                               atol=1e-9)


def _pairs_along_the_road(gaps, xs, length=4.0, width=2.0, lead_width=3.0):
    """Ego cars right beside a 4 x 3 lead car at each x, ``gap`` between their sides."""
    ego = _rects([(x, 1.5 + gap + width / 2, 0) for x, gap in zip(xs, gaps)], length, width)
    lead = _rects([(x, 0, 0) for x in xs], 4.0, lead_width)
    return ego, lead


@pytest.mark.parametrize("xs", [
    [0.0, 1000.0, 2000.0, 3000.0],  # the pairs far apart along the road
    [3000.0, -2000.0, 10.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
])
def test_the_run_minimum_is_the_closest_pair_wherever_it_is(xs):
    gaps = [3.0, 0.75, 2.0, 1.25]  # the closest is the second pair
    ego, lead = _pairs_along_the_road(gaps, xs)
    assert min_rectangle_clearance(ego, lead) == 0.75
    assert min_rectangle_clearance(lead, ego) == 0.75
    # the closest pair last, the others' centres closer than its own
    order = [0, 2, 3, 1]
    ego, lead = _pairs_along_the_road([gaps[i] for i in order], [xs[i] for i in order])
    assert min_rectangle_clearance(ego, lead) == 0.75


def test_the_run_minimum_of_a_lead_car_longer_than_the_centre_distance_suggests():
    # a 20 x 3 truck: row 0's car is 12.5 m from its centre but 0.5 m from its front (the
    # truck's half length counts); row 1's car is 4 m from its centre, 1.5 m from its side
    ego = _rects([(12.5, 0, 0), (0, 4.0, 0)], 4.0, 2.0)
    lead = _rects([(0, 0, 0), (0, 0, 0)], 20.0, 3.0)
    assert rectangle_clearance(ego, lead).tolist() == [0.5, 1.5]
    assert min_rectangle_clearance(ego, lead) == 0.5
    assert min_rectangle_clearance(lead, ego) == 0.5


# Rows built so that a bound computed wrongly drops the pair that holds the minimum: a
# 4 x 2 car and a 20 x 3 truck, both straight; (car x, car y, truck x, truck y) per row.
TRUCK_ROWS = {
    # the car 2 m ahead of the truck (centres level), 0.5 m beside it: a bound that reads
    # one coordinate only puts the first pair at distance 0
    "ahead and beside": ([(14, 0, 0, 0), (0, 3, 0, 0)], [2.0, 0.5]),
    # the truck's corner -(10, 1.5) off the origin on one side, the other pair 2 m beside:
    # a reach measured from the origin instead of the truck's centre is 0 there
    "a truck centred half a diagonal off": ([(8, -0.75, -5, -0.75), (100, 4.5, 100, 0)],
                                            [1.0, 2.0]),
    # the car 1 m ahead of a truck 17.5 m behind the mean of all the car's coordinates, a
    # pair 2 m beside right at that mean: one centre for every row prunes the closest pair
    "far from the cars' mean": ([(-4.5, 0, -17.5, 0), (0, 4.5, 0, 0)], [1.0, 2.0]),
}


@pytest.mark.parametrize("rows, expected", TRUCK_ROWS.values(), ids=TRUCK_ROWS)
def test_the_run_minimum_keeps_the_closest_pair_of_a_car_and_a_truck(rows, expected):
    car = _rects([(x, y, 0) for x, y, _, _ in rows], 4.0, 2.0)
    truck = _rects([(x, y, 0) for _, _, x, y in rows], 20.0, 3.0)
    assert rectangle_clearance(car, truck).tolist() == expected
    assert min_rectangle_clearance(car, truck) == min(expected)
    assert min_rectangle_clearance(truck, car) == min(expected)


def test_the_run_minimum_of_one_row_and_of_none():
    assert min_rectangle_clearance(_rect(0, 0), _rect(0, 6, 0, 10, 3)) == 3.5
    empty = np.empty((0, 4, 2))
    assert math.isnan(min_rectangle_clearance(empty, empty))


L, W = 4.0, 2.0  # min_car_clearance: both cars one size


def test_the_summary_minimum_by_hand_turned_far_and_overlapping():
    # row 0: beside, 3 m apart; row 1: 1e6 m down the road, 2 m apart (the minimum);
    # row 2: the ego car turned across the road (x in [-10, -8]), 6 m behind the lead's rear
    x = np.array([0.0, 1e6, -9.0])
    y = np.array([5.0, 4.0, 0.0])
    theta = np.array([0.0, 0.0, math.pi / 2])
    lead_x, lead_y = np.array([0.0, 1e6, 0.0]), np.zeros(3)
    assert min_car_clearance(x, y, theta, lead_x, lead_y, L, W) == 2.0
    rows = [0, 2]
    assert min_car_clearance(x[rows], y[rows], theta[rows], lead_x[rows], lead_y[rows],
                             L, W) == 3.0
    assert min_car_clearance(x[2:], y[2:], theta[2:], lead_x[2:], lead_y[2:], L, W) == \
        pytest.approx(6.0, abs=1e-12)
    # the cars overlapping at one row: a collision, clearance 0
    assert min_car_clearance(np.array([0.0, 1.0]), np.array([5.0, 1.5]), np.zeros(2),
                             np.zeros(2), np.zeros(2), L, W) == 0.0


def test_the_summary_minimum_is_the_closest_row_even_when_its_box_is_not():
    # row 0 turned 45 degrees off the lead car's front left corner: its axis-aligned box
    # (half extents 3 cos 45 each way) is 0.1 sqrt 2 m from the lead car, the car itself
    # 1 + 0.1 sqrt 2 m (the lead's corner faces the middle of its 2 m rear edge, 3.1 sqrt 2
    # m from its centre); row 1 straight, 1 m beside: the minimum is row 1's
    half = 3.0 * math.cos(math.pi / 4)
    x, y = np.array([2.0 + half + 0.1, 0.0]), np.array([1.0 + half + 0.1, 1.0 + 1.0 + W / 2])
    theta, lead = np.array([math.pi / 4, 0.0]), np.zeros(2)
    assert min_car_clearance(x[:1], y[:1], theta[:1], lead[:1], lead[:1], L, W) == \
        pytest.approx(1.0 + 0.1 * math.sqrt(2), abs=1e-12)
    assert min_car_clearance(x, y, theta, lead, lead, L, W) == 1.0
    assert min_car_clearance(x[::-1], y[::-1], theta[::-1], lead, lead, L, W) == 1.0


def test_the_summary_minimum_of_cars_wider_than_long():
    # 1.5 m long, 2.5 m wide: one row 1 m beside the lead, one 1.25 m ahead; a box bound
    # that takes the half length for the half width drops the row beside
    x, y = np.array([0.0, 2.75]), np.array([3.5, 0.0])
    zeros = np.zeros(2)
    assert min_car_clearance(x, y, zeros, zeros, zeros, 1.5, 2.5) == 1.0
    assert min_car_clearance(x[1:], y[1:], zeros[1:], zeros[1:], zeros[1:], 1.5, 2.5) == 1.25


def test_no_rows_no_minimum():
    empty = np.empty(0)
    assert math.isnan(min_car_clearance(empty, empty, empty, empty, empty, L, W))


@pytest.mark.parametrize("column", ["x", "theta", "lead_y"])
def test_nan_rows_count_as_a_collision_and_print_no_warnings(column):
    # a failed plant's NaN rows: as rectangle_clearance counts them (no separating axis
    # holds), and no numpy RuntimeWarning on the user's terminal; lead_y NaN on every row
    rows = {"x": np.array([0.0, 1.0]), "y": np.array([5.0, 5.0]), "theta": np.zeros(2),
            "lead_x": np.zeros(2), "lead_y": np.zeros(2)}
    rows[column][1 if column != "lead_y" else slice(None)] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert min_car_clearance(*rows.values(), L, W) == 0.0


def test_the_last_rows_of_a_diverging_plant_print_no_warnings():
    # a plant that blows up records huge finite positions before the master stops it at the
    # first non-finite one: no numpy overflow warning on the user's terminal
    x, lead_x = np.array([0.0, 1e200, 1e308]), np.array([0.0, -1e200, -1e308])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        min_car_clearance(x, np.full(3, 5.0), np.zeros(3), lead_x, np.zeros(3), L, W)


def test_a_near_tie_of_cars_wider_than_long_keeps_the_closer_row():
    # 1.5 x 2.5 m cars within 1 m of the origin (the margin's scale is the cars' size plus
    # the largest coordinate): row B straight, 0.02 m from the lead; row A turned by 0.5
    # rad, its box overlapping the lead's, the car itself 2e-11 m farther than B. The
    # minimum of the two rows is the smaller of each row's own
    def minimum(rows):
        return min_car_clearance(x[rows], y[rows], theta[rows], lead_x[rows], lead_y[rows],
                                 1.5, 2.5)

    x, y, theta = np.array([0.8686161955080193, 0.57]), np.array([0.9, 0.0]), np.array([0.5, 0])
    lead_x, lead_y = np.full(2, -0.95), np.zeros(2)
    a, b = minimum([0]), minimum([1])
    assert 0 < a - b < 5e-11 and b == pytest.approx(0.02, abs=1e-15)
    assert minimum([0, 1]) == b and minimum([1, 0]) == b
