"""The intention belief: Bayes' rule with floors, and the exploration bonus r_B (section 3.3)."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from sumo_ipl.errors import InputError
from sumo_ipl.planners.belief import (BELIEF_FLOOR, IntentionBelief, bayes_update, class_posteriors,
                                      observed_likelihood, reward_bonus, uniform)

prob = st.floats(0.0, 1.0, allow_nan=False)
beliefs = st.floats(0.0, 1.0).map(lambda p: np.array([p, 1.0 - p]))
likelihoods = st.tuples(prob, prob).map(np.array)


@given(beliefs, likelihoods)
def test_posterior_is_a_distribution(b, lik):
    post = bayes_update(b, lik)
    assert np.all(post >= 0)
    assert post.sum() == pytest.approx(1.0, abs=1e-12)


@given(beliefs, st.lists(likelihoods, min_size=1, max_size=50))
def test_floor_keeps_every_intention_possible(b, liks):
    for lik in liks:
        b = bayes_update(b, lik)
    assert b.min() >= BELIEF_FLOOR / (1 + 2 * BELIEF_FLOOR) - 1e-15


@given(st.floats(0.02, 0.98), st.floats(0.05, 0.95), st.floats(0.05, 0.95))
def test_moves_towards_the_intention_that_explains_the_data(p0, l0, l1):
    b = np.array([p0, 1 - p0])
    post = bayes_update(b, np.array([l0, l1]))
    if l0 > l1 + 1e-9:  # likelihoods a rounding error apart (0.95 vs 0.9499999999999998) leave it be
        assert post[0] > p0
    elif l1 > l0 + 1e-9:
        assert post[1] > 1 - p0
    else:
        assert post == pytest.approx(b)


def test_repeated_evidence_converges_to_the_explaining_intention():
    """Actions drawn from intention 1's class probabilities drive the belief to intention 1."""
    probs = np.array([[0.1, 0.8, 0.1], [0.7, 0.2, 0.1]])  # (intention, class): 1 brakes, 0 keeps
    late_means = []
    for seed in range(50):
        rng = np.random.default_rng(seed)
        belief = IntentionBelief(("aggressive", "conservative"))
        trajectory = []
        for _ in range(60):
            belief.update(probs[:, rng.choice(3, p=probs[1])])
            trajectory.append(belief.p("conservative"))
        late_means.append(np.mean(trajectory[30:]))
    # the floor keeps the belief responsive (a run of "keep" costs confidence), so judge whole runs
    assert min(late_means) > 0.5
    assert np.mean(late_means) > 0.9


def test_one_impossible_action_does_not_rule_an_intention_out():
    b = bayes_update(np.array([0.5, 0.5]), np.array([1.0, 0.0]))
    assert b[1] > 0
    for _ in range(3):  # and it comes back once the evidence turns
        b = bayes_update(b, np.array([0.05, 0.9]))
    assert b[1] > 0.5


def test_hand_worked_update():
    # b = (0.5, 0.5), likelihoods (0.2, 0.6): posterior (0.25, 0.75), above the floor
    assert bayes_update(np.array([0.5, 0.5]), np.array([0.2, 0.6])) == pytest.approx([0.25, 0.75])


def test_bonus_is_zero_when_intentions_act_alike_and_positive_when_they_differ():
    b = uniform(2)
    same = np.array([[0.2, 0.6, 0.2], [0.2, 0.6, 0.2]])
    assert reward_bonus(b, same) == pytest.approx(0.0, abs=1e-12)
    differ = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    # each class reveals the intention: the belief moves from 0.5 to 0.99/1.01 -> L1 = 2 * (0.99/1.01 - 0.5)
    assert reward_bonus(b, differ) == pytest.approx(2 * (1 / 1.01 - 0.5), rel=1e-3)


@given(st.floats(0.0, 1.0), st.lists(st.floats(0.01, 1.0), min_size=6, max_size=6))
def test_bonus_bounds_and_mixture(p, raw):
    probs = np.array(raw).reshape(2, 3)
    probs /= probs.sum(axis=1, keepdims=True)
    b = np.array([p, 1 - p])
    mix, post = class_posteriors(b, probs)
    assert mix.sum() == pytest.approx(1.0)
    assert np.allclose(post.sum(axis=-1), 1.0)
    assert 0.0 <= reward_bonus(b, probs) <= 2.0


def test_vectorised_over_cells_equals_one_by_one():
    rng = np.random.default_rng(0)
    probs = rng.dirichlet(np.ones(3), size=(5, 7, 2))  # (5, 7, intention, class)
    b = np.array([0.3, 0.7])
    many = reward_bonus(b, probs)
    one = [[reward_bonus(b, probs[i, j]) for j in range(7)] for i in range(5)]
    assert many == pytest.approx(np.array(one))


def test_bad_prior_or_floor_is_refused():
    with pytest.raises(InputError, match="sum"):
        IntentionBelief(("aggressive", "conservative"), prior=np.array([0.9, 0.9]))
    with pytest.raises(InputError, match="floor"):
        IntentionBelief(("aggressive", "conservative"), belief_floor=0.6)


def test_a_car_at_rest_seen_to_keep_may_have_meant_to_brake():
    probs = np.array([[0.1, 0.8, 0.1], [0.9, 0.05, 0.05]])  # (aggressive, conservative) x (dec, keep, acc)
    edges = (-0.2, 0.2)
    moving = observed_likelihood(probs, 1, 5.0, 8.33, 0.5, edges)
    assert moving == pytest.approx([0.8, 0.05])
    at_rest = observed_likelihood(probs, 1, 0.0, 8.33, 0.5, edges)  # braking is seen as keeping
    assert at_rest == pytest.approx([0.9, 0.95])
    at_top = observed_likelihood(probs, 1, 8.33, 8.33, 0.5, edges)  # speeding up is seen as keeping
    assert at_top == pytest.approx([0.9, 0.1])
    assert observed_likelihood(probs, 0, 0.0, 8.33, 0.5, edges) == pytest.approx([0.1, 0.9])


def test_two_intention_bonus_equals_the_general_formula():
    """reward_bonus's written-out two-intention path gives E_c ||tau(b, c) - b||_1 of the general one."""
    from sumo_ipl.planners.belief import class_posteriors, reward_bonus

    rng = np.random.default_rng(0)
    for _ in range(200):
        b = rng.dirichlet([1, 1])
        p = rng.dirichlet([1, 1, 1], size=(30, 2))
        p[rng.random(p.shape) < 0.1] = 0.0  # likelihoods under the floor
        mix, post = class_posteriors(b, p)
        assert np.allclose(reward_bonus(b, p), (mix * np.abs(post - b).sum(-1)).sum(-1), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("n_intentions", [2, 3])
def test_one_belief_per_pair_is_each_pair_alone(n_intentions):
    """A belief per leading axis (one per pair, broadcast over that pair's cells) gives each pair's
    r_B and posteriors exactly as its own belief alone would (the written-out 2-intention case too)."""
    rng = np.random.default_rng(5)
    beliefs = rng.dirichlet(np.ones(n_intentions), size=4)  # (P, n)
    probs = rng.dirichlet(np.ones(3), size=(4, 5, 6, n_intentions))  # (P, cells..., n, classes)
    together = reward_bonus(beliefs, probs)
    mix, post = class_posteriors(beliefs, probs)
    assert together.shape == (4, 5, 6)
    for p in range(4):
        np.testing.assert_array_equal(together[p], reward_bonus(beliefs[p], probs[p]))
        mix_p, post_p = class_posteriors(beliefs[p], probs[p])
        np.testing.assert_allclose(mix[p], mix_p, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(post[p], post_p)
