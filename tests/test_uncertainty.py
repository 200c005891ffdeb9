"""Payload composition on the true model; nominal errors scale exactly what they claim."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_papers_models import lee_eq46

import smcpin
from smcpin.uncertainty import ModelError, Payload, nominal_model, total_mass_and_com, true_model


def test_point_payload_adds_mass_at_the_tip(lee, rng):
    q = rng.uniform(-1, 1, 2)
    mass, com = total_mass_and_com(true_model(lee.model, [Payload(0.5, "tip")]), q)
    # independent: point masses at the elbow and (twice) at the tip
    elbow = 0.23 * np.array([np.cos(q[0]), 0, np.sin(q[0])])
    tip = elbow + 0.23 * np.array([np.cos(q.sum()), 0, np.sin(q.sum())])
    assert mass == pytest.approx(0.782 * 2 + 0.5, rel=1e-12)
    np.testing.assert_allclose(com, (0.782 * elbow + (0.782 + 0.5) * tip) / mass, rtol=1e-12, atol=1e-14)


def test_payload_on_lee_arm_is_eq46_with_a_heavier_m2(lee, rng):
    model = true_model(lee.model, [Payload(1.0, "tip")])
    data = model.createData()
    for _ in range(10):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        M, h = lee_eq46(q, qd, m2=0.782 + 1.0)
        np.testing.assert_allclose(pin.crba(model, data, q), M, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(pin.nonLinearEffects(model, data, q, qd), h, rtol=1e-9, atol=1e-12)


def test_full_inertia_payload_follows_the_parallel_axis_theorem():
    robot = smcpin.make_chain(1, masses=2.0, lengths=0.4, radius=0.01)
    offset = np.array([0.05, 0.02, -0.03])  # from the tip frame
    I_c = np.diag([0.01, 0.02, 0.03])
    model = true_model(robot.model, [Payload(1.5, "tip", offset, I_c)])
    # about the joint axis (-y): link rod + payload's own inertia about y + m d^2 off the axis
    r = np.array([0.4, 0.0, 0.0]) + offset
    link = 2.0 * (3 * 0.01**2 + 0.4**2) / 12 + 2.0 * 0.2**2
    payload = I_c[1, 1] + 1.5 * (r[0] ** 2 + r[2] ** 2)
    M = pin.crba(model, model.createData(), np.zeros(1))
    assert M[0, 0] == pytest.approx(link + payload, rel=1e-12)


def test_nominal_errors_scale_lee_arm_exactly(lee, rng):
    nominal = nominal_model(lee.model, ModelError(mass=0.1, length=0.1))
    data = nominal.createData()
    for _ in range(10):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        M, h = lee_eq46(q, qd, m1=0.9 * 0.782, m2=0.9 * 0.782, l1=0.9 * 0.23, l2=0.9 * 0.23)
        np.testing.assert_allclose(smcpin.NominalModel(nominal).mass_matrix(q[:, None])[0], M, rtol=1e-12)
        np.testing.assert_allclose(pin.nonLinearEffects(nominal, data, q, qd), h, rtol=1e-9, atol=1e-12)
    # the tip frame moved with the link
    assert nominal.frames[nominal.getFrameId("tip")].placement.translation[0] == pytest.approx(0.9 * 0.23)
    # the true model is untouched
    assert lee.model.inertias[2].mass == pytest.approx(0.782)


def test_per_body_errors_scale_each_body(panda):
    nb = panda.model.njoints - 1
    mass_err = np.linspace(-0.2, 0.2, nb)
    length_err = np.linspace(0.1, -0.1, nb)
    nominal = nominal_model(panda.model, ModelError(mass=mass_err, length=length_err))
    for j in range(1, panda.model.njoints):
        true_i, nom_i = panda.model.inertias[j], nominal.inertias[j]
        a, b = 1 - mass_err[j - 1], 1 - length_err[j - 1]
        assert nom_i.mass == pytest.approx(a * true_i.mass, rel=1e-12)
        np.testing.assert_allclose(nom_i.lever, b * true_i.lever, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(nom_i.inertia, a * b * b * true_i.inertia, rtol=1e-12, atol=1e-15)
        parent = panda.model.parents[j]
        scale = 1 - length_err[parent - 1] if parent > 0 else 1.0
        np.testing.assert_allclose(
            nominal.jointPlacements[j].translation,
            scale * panda.model.jointPlacements[j].translation,
            rtol=1e-12,
            atol=1e-15,
        )


def test_random_errors_are_seeded_and_bounded():
    a = ModelError.random(0.1, 7, seed=4)
    b = ModelError.random(0.1, 7, seed=4)
    c = ModelError.random(0.1, 7, seed=5)
    np.testing.assert_array_equal(a.mass, b.mass)
    assert not np.array_equal(a.mass, c.mass)
    assert np.all(np.abs(a.mass) <= 0.1) and np.all(np.abs(a.length) <= 0.1)


def test_bad_uncertainty_inputs_are_refused(lee):
    with pytest.raises(smcpin.InputError, match="payload mass must be positive"):
        Payload(-1.0)
    with pytest.raises(smcpin.UnknownNameError, match="unknown frame 'hand'"):
        true_model(lee.model, [Payload(1.0, "hand")])
    with pytest.raises(smcpin.ShapeError, match="mass error"):
        nominal_model(lee.model, ModelError(mass=[0.1, 0.1, 0.1]))
    with pytest.raises(smcpin.InputError, match="below 1"):
        ModelError(mass=1.5)
    with pytest.raises(smcpin.InputError, match="finite"):
        ModelError(length=float("nan"))
    with pytest.raises(smcpin.ShapeError, match="payload inertia"):
        Payload(1.0, inertia=np.eye(2))


def test_ferrara_errors_scale_links_not_rotors(ferrara):
    """Per-link errors: the rotors (mimic joints, motor data) keep their inertia, so the
    k_r^2 I_m terms of b11 and b22 are the same in the nominal model."""
    nominal = nominal_model(ferrara.model, ModelError(mass=[0.1, 0.2], length=[0.1, 0.0]))
    for name in ("motor1_rotor_joint", "motor2_rotor_joint"):
        j = ferrara.model.getJointId(name)
        assert nominal.inertias[j].mass == ferrara.model.inertias[j].mass
        np.testing.assert_array_equal(nominal.inertias[j].inertia, ferrara.model.inertias[j].inertia)
    # motor 2 sits at the end of link 1, whose length is 10 % short in the nominal model
    j2 = ferrara.model.getJointId("motor2_rotor_joint")
    assert nominal.jointPlacements[j2].translation[0] == pytest.approx(0.9)
    # closed form of b22 with link-2 mass 0.8 x 50 kg (length exact): rotor term unchanged
    M = smcpin.NominalModel(nominal).mass_matrix(np.zeros((2, 1)))[0]
    assert M[1, 1] == pytest.approx(0.8 * 10 + 0.8 * 50 * 0.25 + 100**2 * 0.01, rel=1e-12)
    with pytest.raises(smcpin.ShapeError, match=r"links of joint1, joint2"):
        nominal_model(ferrara.model, ModelError(mass=[0.1, 0.1, 0.1, 0.1]))


def test_a_payload_inertia_that_no_rigid_body_has_is_refused(lee):
    """Principal moments must meet I1 + I2 >= I3: diag(0.1, 0.1, 0.5) is refused, and so is
    the same inertia turned (the block [[a, b], [b, a]] has the moments a - b and a + b:
    a = 0.3, b = 0.2 gives 0.1 and 0.5); a flat disk (I1 + I2 = I3) and a rod are bodies."""
    turned = np.array([[0.3, 0.2, 0.0], [0.2, 0.3, 0.0], [0.0, 0.0, 0.1]])
    assert np.linalg.eigvalsh(turned) == pytest.approx([0.1, 0.1, 0.5], rel=1e-12)  # the closed form
    for inertia in (np.diag([0.1, 0.1, 0.5]), turned):
        with pytest.raises(smcpin.InputError, match=r"principal moments 0.1, 0.1, 0.5, which no rigid body has"):
            Payload(1.0, "tip", inertia=inertia)
    disk = Payload(1.0, "tip", inertia=np.array([[0.15, 0.05, 0.0], [0.05, 0.15, 0.0], [0.0, 0.0, 0.3]]))
    assert np.trace(disk.inertia) == pytest.approx(0.6)
    assert Payload(1.0, "tip", inertia=np.diag([0.0, 0.1, 0.1])).inertia[2, 2] == 0.1


def test_payload_without_frame_goes_to_the_end_effector(lee):
    unc = smcpin.Uncertainty(payloads=(Payload(0.5),)).resolved(lee.end_effector)
    assert unc.payloads[0].frame == "tip"
    res = smcpin.simulate(lee, "ctm", duration=0.01, uncertainty=smcpin.Uncertainty(payloads=(Payload(0.5),)))
    assert res.settings["uncertainty"]["payloads"][0]["frame"] == "tip"
