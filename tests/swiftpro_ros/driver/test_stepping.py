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


COUNT_DEG = 360.0 / 4096.0


def counted(read: np.ndarray) -> np.ndarray:
    """A reading as the 12-bit encoders give it: rounded to a count."""
    return np.round(read / COUNT_DEG) * COUNT_DEG


def test_a_pair_where_the_arm_stood_elsewhere_is_left_out_of_the_relation():
    # As on 3.2.0 itself: one far-out pose read 4 counts off its neighbours' relation in some runs.
    rng = np.random.default_rng(8)
    poses = rng.uniform([20, 10, 10], [170, 130, 110], (13, 3))
    spoilt, without = SteppingRelation(), SteppingRelation()
    for k, commanded in enumerate(poses):
        read = counted(encoders(commanded))
        spoilt.add(commanded, read - (np.array([4, 0, 0]) * COUNT_DEG if k == 6 else 0.0))
        if k != 6:
            without.add(commanded, read)
    wanted = np.array([44.4, 100.0, 20.0])
    # The base's relation is the one without that pair (the other joints' keep it: it is good there).
    assert abs(spoilt.command_for(wanted)[0] - without.command_for(wanted)[0]) < 1e-9
    assert abs(encoders(spoilt.command_for(wanted))[0] - wanted[0]) < 0.015
    # Had it been kept, the base's relation would have missed by more.
    base = np.radians(poses[:, 0])
    design = np.stack([np.ones(13)] + [f(o * base) for o in (1, 2) for f in (np.cos, np.sin)], axis=-1)
    offsets = counted(encoders(poses))[:, 0] - poses[:, 0]
    offsets[6] -= 4 * COUNT_DEG
    kept, *_ = np.linalg.lstsq(design, offsets, rcond=None)
    at = np.array([1.0, *(f(o * np.radians(44.4)) for o in (1, 2) for f in (np.cos, np.sin))])
    assert abs(at @ kept - (encoders(wanted)[0] - wanted[0])) > 0.03


def test_good_pairs_are_all_kept_whatever_their_rounding():
    rng = np.random.default_rng(9)
    relation = SteppingRelation()
    poses = rng.uniform([20, 10, 10], [170, 130, 110], (30, 3))
    for commanded in poses:
        relation.add(commanded, counted(encoders(commanded)))
    offsets = counted(encoders(poses)) - poses
    for joint, (harmonics, coefficients) in enumerate(relation._fitted()):
        design = np.stack([np.ones(len(poses))] + [f(o * np.radians(poses[:, joint])) for o in range(1, harmonics + 1)
                                                   for f in (np.cos, np.sin)], axis=-1)
        plain, *_ = np.linalg.lstsq(design, offsets[:, joint], rcond=None)
        assert np.allclose(coefficients, plain)  # the plain fit of every pair: none left out
