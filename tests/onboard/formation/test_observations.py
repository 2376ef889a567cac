"""Cleaning a step's observations: pairs or neighbour records in, finite
observations of other boats out, the covariance carried along."""
import math

import pytest

from onboard.formation.observations import Observation, clean_observations, observation
from onboard.perception.record import NeighbourRecord


def record(j, x, y, cov=None):
    return NeighbourRecord(neighbour_id=j, capture_ms=1000, x_fwd_m=x, y_stbd_m=y, cov_m2=cov, tag_id=j)


def test_pairs_become_observations_without_covariance():
    assert observation((3.0, -1.5)) == Observation(3.0, -1.5, None)
    assert observation([1, 2]) == Observation(1.0, 2.0, None)
    assert isinstance(observation((1, 2)).x_fwd_m, float)


def test_records_carry_their_covariance():
    o = observation(record(4, 2.0, 0.5, (0.01, -0.002, 0.04)))
    assert o == Observation(2.0, 0.5, (0.01, -0.002, 0.04))
    assert o.xy == (2.0, 0.5)
    assert observation(record(4, 2.0, 0.5)).cov_m2 is None


@pytest.mark.parametrize("cov", [(float("nan"), 0.0, 0.01), (0.01, float("inf"), 0.01),
                                 (0.01, 0.0, -float("inf")), (-0.01, 0.0, 0.01), (0.01, 0.0),
                                 ("a", 0.0, 0.01), 7.0])
def test_a_broken_covariance_is_unknown_and_keeps_the_position(cov):
    o = observation(record(4, 2.0, 0.5, cov))
    assert o == Observation(2.0, 0.5, None)


@pytest.mark.parametrize("value", [(float("nan"), 1.0), (1.0, float("inf")), None, ("a", 2), (0.1,),
                                   record(4, float("nan"), 0.5, (0.01, 0.0, 0.01)), object()])
def test_values_without_a_finite_position_are_left_out(value):
    assert observation(value) is None
    assert clean_observations({4: value}) == {}


def test_cleaning_keeps_order_and_drops_the_boats_own_id():
    raw = {9: (1.0, 1.0), 3: record(3, 2.0, -2.0, (0.1, 0.0, 0.1)), 5: (0.0, 0.0), 7: (math.nan, 0.0)}
    clean = clean_observations(raw, own_id=5)
    assert list(clean) == [9, 3]
    assert clean[3].cov_m2 == (0.1, 0.0, 0.1)
    assert list(clean_observations(raw)) == [9, 3, 5]
