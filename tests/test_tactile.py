"""Contact point on the tip sphere from a wrist force/torque reading."""

import numpy as np

from drake_tactile.tactile import contact_point_on_sphere


def test_frictionless_reading_gives_point_against_the_force():
    c = np.array([0.1, -0.2, 0.3])
    f = np.array([0.0, 0.0, 4.0])  # the object pushes the tip up
    p = contact_point_on_sphere(c, 0.02, f, np.zeros(3))
    np.testing.assert_allclose(p, c - [0, 0, 0.02], atol=1e-12)


def test_recovers_an_arbitrary_contact_with_friction():
    rng = np.random.default_rng(3)
    c = rng.normal(size=3)
    r = 0.03
    for _ in range(50):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        p_true = c + r * u
        # inward normal force plus a tangential friction part (mu = 0.3)
        t = np.cross(u, rng.normal(size=3))
        t /= np.linalg.norm(t)
        f = -3.0 * u + 0.9 * t
        torque = np.cross(p_true - c, f)
        p = contact_point_on_sphere(c, r, f, torque)
        np.testing.assert_allclose(p, p_true, atol=1e-9)


def test_zero_force_returns_centre():
    c = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(
        contact_point_on_sphere(c, 0.02, np.zeros(3), np.zeros(3)), c
    )
