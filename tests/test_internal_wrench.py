"""The internal wrench of two grasps: the part that does not move the object, and its components."""

from __future__ import annotations

import numpy as np
import pytest

from dualmm.errors import InvalidArrayError
from dualmm.plants import internal_wrench


def resultant_about_midpoint(p1, p2, w1, w2):
    """(F, M_c): the total force and the total moment about the midpoint."""
    c = 0.5 * (p1 + p2)
    force = w1[:3] + w2[:3]
    moment = w1[3:] + w2[3:] + np.cross(p1 - c, w1[:3]) + np.cross(p2 - c, w2[:3])
    return force, moment


def test_an_equally_shared_load_has_no_internal_part():
    p1, p2 = np.array([0.1, 0.4, 0.3]), np.array([-0.2, 0.5, 0.25])
    share = np.array([0.3, -0.2, 2.45, 0.01, 0.02, -0.03])
    internal = internal_wrench(p1, p2, share, share)
    np.testing.assert_array_equal(internal.force, 0.0)
    np.testing.assert_array_equal(internal.moment, 0.0)


def test_internal_pairs_are_recovered_exactly_under_any_external_load():
    rng = np.random.default_rng(3)
    for _ in range(100):
        p1, p2 = rng.normal(size=3), rng.normal(size=3)
        r = p2 - p1
        f_internal, m_internal = rng.normal(size=3), rng.normal(size=3)
        pair1 = np.concatenate((f_internal, m_internal + 0.5 * np.cross(r, f_internal)))
        pair2 = np.concatenate((-f_internal, -m_internal + 0.5 * np.cross(r, f_internal)))
        force, moment = resultant_about_midpoint(p1, p2, pair1, pair2)
        np.testing.assert_allclose(force, 0.0, atol=1e-12)  # the pair does not move the object
        np.testing.assert_allclose(moment, 0.0, atol=1e-12)
        external = rng.normal(size=6)
        internal = internal_wrench(p1, p2, pair1 + external / 2, pair2 + external / 2)
        np.testing.assert_allclose(internal.force, f_internal, atol=1e-12)
        np.testing.assert_allclose(internal.moment, m_internal, atol=1e-12)
        e = r / np.linalg.norm(r)
        np.testing.assert_allclose(internal.squeeze, f_internal @ e, atol=1e-12)
        np.testing.assert_allclose(internal.twist, m_internal @ e, atol=1e-12)
        np.testing.assert_allclose(internal.shear @ e, 0.0, atol=1e-12)
        np.testing.assert_allclose(internal.bending + internal.twist * e, m_internal, atol=1e-12)


def test_grasps_pushing_together_squeeze_positive_and_pulling_apart_negative():
    p1, p2 = np.array([0.147, 0.4, 0.27]), np.array([-0.147, 0.4, 0.27])  # e = −x
    push = np.array([-3.0, 0, 0, 0, 0, 0])  # on the object at p1, towards p2
    internal = internal_wrench(p1, p2, push, -push)
    assert internal.squeeze == pytest.approx(3.0)
    assert internal_wrench(p1, p2, -push, push).squeeze == pytest.approx(-3.0)


def test_batches_of_rows_and_bad_shapes():
    rng = np.random.default_rng(4)
    p1, p2, w1, w2 = (
        rng.normal(size=(5, 3)),
        rng.normal(size=(5, 3)),
        rng.normal(size=(5, 6)),
        rng.normal(size=(5, 6)),
    )
    batch = internal_wrench(p1, p2, w1, w2)
    assert batch.force.shape == (5, 3) and batch.squeeze.shape == (5,)
    np.testing.assert_allclose(batch.twist[2], internal_wrench(p1[2], p2[2], w1[2], w2[2]).twist)
    with pytest.raises(InvalidArrayError, match=r"\(\.\.\., 6\)"):
        internal_wrench(p1, p2, w1[:, :3], w2)
    with pytest.raises(InvalidArrayError, match="apart"):
        internal_wrench(p1[0], p1[0], w1[0], w2[0])
