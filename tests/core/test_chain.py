"""core/chain.py: the two configurations' chains invert each other and match the frames' definitions."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handeye_cli.core import chain, se3
from handeye_cli.model import Configuration


def _random_T(rng, n=None):
    shape = () if n is None else (n,)
    R = se3.matrix_from_rotvec(rng.normal(size=shape + (3,)))
    return se3.make_T(R, rng.normal(size=shape + (3,)))


@settings(deadline=None, max_examples=40)
@given(seed=st.integers(0, 2**32 - 1), configuration=st.sampled_from(list(Configuration)))
def test_the_chain_and_its_inverse_round_trip(seed, configuration):
    rng = np.random.default_rng(seed)
    X, Y, P = _random_T(rng), _random_T(rng), _random_T(rng, 5)
    C = chain.cam_T_target(configuration, X, Y, P)
    np.testing.assert_allclose(chain.base_T_flange(configuration, X, Y, C), P, atol=1e-9)
    if configuration is Configuration.eye_to_hand:  # P Y = X C
        np.testing.assert_allclose(P @ Y, X @ C, atol=1e-9)
    else:  # P X C = Y
        np.testing.assert_allclose(P @ X @ C, np.broadcast_to(Y, C.shape), atol=1e-9)


def test_perturb_is_a_left_rotation_and_an_added_translation():
    rng = np.random.default_rng(3)
    T0, d = _random_T(rng), rng.normal(size=6) * 0.1
    T = chain.perturb(T0, d)
    np.testing.assert_allclose(T[:3, :3], se3.matrix_from_rotvec(d[:3]) @ T0[:3, :3], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], T0[:3, 3] + d[3:], atol=1e-12)
    np.testing.assert_allclose(chain.perturb(T0, np.zeros(6)), T0, atol=1e-15)


def test_the_chain_takes_a_configuration_by_its_name_too():
    """A name read from an artefact ("eye_to_hand") must not fall through to the eye-in-hand chain."""
    rng = np.random.default_rng(5)
    X, Y, P = _random_T(rng), _random_T(rng), _random_T(rng, 3)
    for configuration in Configuration:
        C = chain.cam_T_target(configuration, X, Y, P)
        np.testing.assert_allclose(chain.cam_T_target(configuration.value, X, Y, P), C, atol=0)
        np.testing.assert_allclose(chain.base_T_flange(configuration.value, X, Y, C), P, atol=1e-9)
