"""ppc.Model: closed forms, identities between the algorithms, URDF options and errors."""

from __future__ import annotations

import numpy as np
import pytest

import ppc
from conftest import REPO


def test_the_paper_arm_matches_its_closed_form():
    m = ppc.Model("two_link")
    assert (m.dof, m.name, m.tip, m.locked) == (2, "two_link", None, {})
    assert np.allclose(m.M([0.0, 0.0]), [[1.157, 0.425], [0.425, 0.405]], atol=1e-12)
    assert np.allclose(m.G(np.zeros(2)), [4.0221, 0.4905], atol=1e-12)
    q = np.array([0.3, -0.7])
    # M22 = I2 + m2 L2^2 / 4; M12 = M22 + m2 L1 L2 cos(q2) / 2 (SPEC 6)
    M = m.M(q)
    assert M[1, 1] == pytest.approx(0.4 + 0.5 * 0.04 / 4, abs=1e-14)
    assert M[0, 1] == pytest.approx(M[1, 1] + 0.5 * 0.5 * 0.4 * 0.2 * np.cos(-0.7), abs=1e-14)
    # gravity exactly compensated: no acceleration at rest
    assert np.allclose(m.forward_dynamics(q, np.zeros(2), m.G(q)), 0.0, atol=1e-12)
    assert m.gravity == (0.0, -9.81, 0.0)


@pytest.mark.parametrize("name", ["two_link", "two_link_urdf", "planar3", "ur5", "panda"])
def test_dynamics_identities(name):
    m = ppc.Model(name)
    n = m.dof
    rng = np.random.default_rng(11)
    q, qd, qdd = rng.normal(0, 0.6, n), rng.normal(0, 1.0, n), rng.normal(0, 2.0, n)
    M, C, G = m.M(q), m.C(q, qd), m.G(q)
    assert M.shape == (n, n) and np.allclose(M, M.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    # nle = C qd + G; inverse and forward dynamics invert each other
    assert np.allclose(m.nle(q, qd), C @ qd + G, atol=1e-10)
    tau = m.inverse_dynamics(q, qd, qdd)
    assert np.allclose(tau, M @ qdd + C @ qd + G, atol=1e-9)
    assert np.allclose(m.forward_dynamics(q, qd, tau), qdd, atol=1e-8)
    # Mdot - 2 C is skew-symmetric (Mdot by a central difference along qd)
    h = 1e-6
    mdot = (m.M(q + h * qd) - m.M(q - h * qd)) / (2 * h)
    s = mdot - 2 * C
    assert np.allclose(s, -s.T, atol=1e-6)


def test_the_urdf_arm_equals_the_closed_form():
    a, b = ppc.Model("two_link"), ppc.Model("two_link_urdf")
    q, qd = np.array([0.4, 1.1]), np.array([-0.3, 0.8])
    assert np.allclose(a.M(q), b.M(q), atol=1e-12) and np.allclose(a.C(q, qd), b.C(q, qd), atol=1e-12)
    assert np.allclose(a.G(q), b.G(q), atol=1e-12)
    urdf = ppc.Model(REPO / "robots" / "two_link.urdf")
    assert urdf.dof == 2 and np.allclose(urdf.G(q), a.G(q), atol=1e-12)


def test_gravity_tip_and_locks():
    assert np.array_equal(ppc.Model("two_link", g=0.0).G([0.3, 0.2]), np.zeros(2))
    assert np.allclose(ppc.Model("ur5", g=0.0).G(np.full(6, 0.3)), 0.0, atol=1e-12)
    full = ppc.Model("panda")
    locked = ppc.Model("panda", lock={full.joint_names[6]: 0.5})
    assert locked.dof == 6 and locked.locked == {full.joint_names[6]: 0.5}
    assert locked.joint_names == full.joint_names[:6]


def test_models_of_a_scenario():
    robot = ppc.Model.from_scenario(set={"robot.mass": [0.8, 0.7]})
    nominal = ppc.Model.from_scenario(set={"robot.mass": [0.8, 0.7], "nominal.mass": [0.8, 0.5]}, which="nominal")
    q = np.array([0.2, 0.1])
    assert robot.M(q)[1, 1] == pytest.approx(0.4 + 0.7 * 0.01, abs=1e-14)
    assert nominal.M(q)[1, 1] == pytest.approx(0.4 + 0.5 * 0.01, abs=1e-14)
    with pytest.raises(ValueError, match="which"):
        ppc.Model.from_scenario(which="plant")


def test_models_that_do_not_load(tmp_path):
    with pytest.raises(ppc.ModelError, match="valid names are: two_link"):
        ppc.Model("two_lnk")
    broken = tmp_path / "arm.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ppc.ModelError) as e:
        ppc.Model(broken)
    assert e.value.path == str(broken) and "is not valid URDF" in str(e.value)
    with pytest.raises(ppc.ModelError, match="cannot read URDF file"):
        ppc.Model(tmp_path / "missing.urdf")
    with pytest.raises(ppc.ModelError, match="tip"):
        ppc.Model("two_link", tip="link2")
    with pytest.raises(TypeError, match="built-in name"):
        ppc.Model(3)  # type: ignore[arg-type]
    m = ppc.Model("two_link")
    with pytest.raises(ValueError, match=r"q: expected shape \(2,\)"):
        m.M(np.zeros(3))
    with pytest.raises(TypeError, match="tau"):
        m.forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(2, dtype=complex))
