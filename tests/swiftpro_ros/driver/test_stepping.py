"""The stepping relation: from (commanded, read) pairs, the command that gives a wanted reading."""
import numpy as np
import pytest

from swiftpro_ros.driver.stepping import FIRST_HARMONIC, SteppingRelation


def encoders(commanded: np.ndarray) -> np.ndarray:
    """A joint set that reads its command plus an offset, a once- and a twice-per-revolution error."""
    rad = np.radians(commanded)
    return commanded + np.array([0.1, -0.25, 0.05]) + 0.2 * np.sin(rad + 1.0) + 0.05 * np.cos(2 * rad)


def test_without_pairs_the_command_is_the_reading():
    assert np.array_equal(SteppingRelation().command_for(np.array([10.0, 20.0, 30.0])), [10.0, 20.0, 30.0])


def test_a_few_pairs_give_the_offset_and_many_give_the_harmonics_too():
    rng = np.random.default_rng(3)
    relation = SteppingRelation()
    poses = rng.uniform([0, 10, 10], [180, 130, 110], (40, 3))
    for commanded in poses[: FIRST_HARMONIC[0] - 1]:
        relation.add(commanded, encoders(commanded))
    wanted = np.array([90.0, 60.0, 50.0])
    few = relation.command_for(wanted)
    for commanded in poses[FIRST_HARMONIC[0] - 1:]:
        relation.add(commanded, encoders(commanded))
    many = relation.command_for(wanted)
    assert np.abs(encoders(many) - wanted).max() < 1e-6  # the harmonics learnt: exact
    assert np.abs(encoders(few) - wanted).max() < 0.6  # the mean offset only
    assert np.abs(encoders(few) - wanted).max() > 10 * np.abs(encoders(many) - wanted).max()


def test_clearing_forgets_what_was_learnt():
    relation = SteppingRelation()
    relation.add(np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0]))
    assert relation.command_for(np.zeros(3)) == pytest.approx([-1.0, -1.0, -1.0])
    relation.clear()
    assert len(relation) == 0 and np.array_equal(relation.command_for(np.zeros(3)), np.zeros(3))
