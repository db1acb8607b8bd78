"""Each selection rule on a hand-made rule with a known answer, through the agent's real step.

One rule (a single crisp state) with four actions whose Q-sets are chosen so that the rules
disagree. The sets are {(0, 9), (1, 8), (2, 7)} (action 0), {(7, 5.5), (9, 5)} (action 1),
{(3, 3)} (action 2) and {(5, 6)} (action 3); the non-dominated part of their union is
everything but (3, 3). (The largest objective 1 is the last row of a set with two rows, so that
reading the wrong end of a sorted set changes the reference point.) So, by hand:

- cardinality: action 0 has 3 vectors in ND(union), action 1 two, action 3 one, action 2 none:
  the greedy choice is action 0;
- pareto: uniform among the actions with a vector in ND(union): 0, 1 and 3, never 2;
- hypervolume, with the per-rule reference lo - 0.1 (hi - lo) = (-0.9, 2.4) (lo = (0, 3),
  hi = (9, 9)): HV = 16.14, 29.69 (25.74 + 7.9 x 0.5), 2.34 and 21.24, so epsilon-greedy on
  it picks action 1;
- the hypervolume softmax draws by (18)-(19) of those four volumes.
"""

from __future__ import annotations

import numpy as np
import pytest

from mofql import FQL, MOFQL, FQLConfig, MOFQLConfig, normalize_hypervolumes, softmax
from mofql.kernels.qtable import TARGET_CODES
from mofql.kernels.selectors import FQL_SELECTOR_CODES, SELECTOR_CODES
from mofql.kernels.update import PAIRING_CODES, PRUNING_CODES
from toy_envs import ChoiceEnv

SETS = [[(0.0, 9.0), (1.0, 8.0), (2.0, 7.0)], [(7.0, 5.5), (9.0, 5.0)], [(3.0, 3.0)], [(5.0, 6.0)]]
HV = np.array([16.14, 29.69, 2.34, 21.24])  # by hand, in the module docstring
#: Direction-greedy is tested with the front preset's targets and pairing (they do not change
#: which action a rule takes), so that its tests compile the step variant the preset's do.
FRONT = {"targets": "front", "pairing": "matched"}


def agent_with_sets(selector: str, **config: object) -> MOFQL:
    env = ChoiceEnv(rewards=[(1.0, 0.0), (0.0, 1.0), (0.4, 0.4), (0.2, 0.2)])
    config = {"K_max": 3, "H": 3, **config}
    cfg = MOFQLConfig(selector=selector, **config)  # type: ignore[arg-type]
    agent = MOFQL(env, cfg, seed=0)
    assert agent.rule_base.n_rules == 1 and agent.counts.shape == (1, 4)
    for a, rows in enumerate(SETS):
        agent.q_sets[0, a, : len(rows)] = rows
        agent.counts[0, a] = len(rows)
    return agent


def choices(agent: MOFQL | FQL, n: int) -> list[int]:
    """The action the rule takes at the start of ``n`` episodes (each draws afresh)."""
    picks = []
    for _ in range(n):
        agent.begin_episode([0.0])
        picks.append(int(agent.firing.choice[0]))
    return picks


def test_the_hand_computed_volumes() -> None:
    from mofql import hypervolume

    ref = [-0.9, 2.4]
    got = [hypervolume(np.array(rows), ref) for rows in SETS]
    np.testing.assert_allclose(got, HV, rtol=1e-12)


def test_cardinality_picks_the_action_with_most_nondominated_vectors() -> None:
    assert set(choices(agent_with_sets("cardinality", epsilon=0.0), 50)) == {0}


def test_pareto_picks_uniformly_among_actions_in_the_front() -> None:
    picks = choices(agent_with_sets("pareto", epsilon=0.0), 600)
    counts = np.bincount(picks, minlength=4)
    assert counts[2] == 0
    # Uniform over {0, 1, 3}: 200 each expected; 140 is more than 5 standard deviations off.
    assert all(c > 140 for c in counts[[0, 1, 3]]), counts


def test_epsilon_greedy_picks_the_largest_hypervolume() -> None:
    assert set(choices(agent_with_sets("epsilon-greedy", epsilon=0.0), 50)) == {1}


def test_epsilon_one_explores_every_action() -> None:
    for selector in ("epsilon-greedy", "cardinality", "pareto"):
        counts = np.bincount(choices(agent_with_sets(selector, epsilon=1.0), 400), minlength=4)
        assert all(c > 50 for c in counts), (selector, counts)


def test_a_fixed_reference_changes_the_hypervolumes() -> None:
    # With ref = (8, 0) only vectors beyond objective 1 = 8 count: action 1 alone has volume.
    agent = agent_with_sets("epsilon-greedy", epsilon=0.0, selection_ref=(8.0, 0.0))
    assert set(choices(agent, 30)) == {1}
    # With ref = (0, 6.5) only action 0's vectors (objective 2 above 6.5) count.
    agent = agent_with_sets("epsilon-greedy", epsilon=0.0, selection_ref=(-1.0, 6.5))
    assert set(choices(agent, 30)) == {0}


@pytest.mark.parametrize("tau", [0.0, 2.0, 40.0])
def test_hypervolume_softmax_draws_with_the_probabilities_of_18_and_19(tau: float) -> None:
    agent = agent_with_sets("hypervolume-softmax", tau=tau)
    probs = softmax(normalize_hypervolumes(HV), tau)
    # The draw is the inverse CDF of the agent's next uniform: feed it uniforms just inside
    # every interval of the CDF and read the chosen actions.
    cdf = np.cumsum(probs)
    lows = np.r_[0.0, cdf[:-1]]
    uniforms = np.r_[lows + 1e-9, cdf - 1e-9]
    expected = np.r_[np.arange(4), np.arange(4)]
    got = []
    for u in uniforms:
        agent.draws.uniforms[:] = u
        agent.draws.position[0] = 0
        agent.begin_episode([0.0])
        got.append(int(agent.firing.choice[0]))
    assert got == expected.tolist()


def test_the_tables_name_distinct_codes() -> None:
    for table in (SELECTOR_CODES, FQL_SELECTOR_CODES, PAIRING_CODES, PRUNING_CODES,
                  TARGET_CODES):  # fmt: skip
        assert len(set(table.values())) == len(table)
    # The config accepts exactly the names of the tables, and the step's rules get their codes.
    for field, table in (("selector", SELECTOR_CODES), ("pairing", PAIRING_CODES),
                         ("pruning", PRUNING_CODES), ("targets", TARGET_CODES)):  # fmt: skip
        for name, code in table.items():
            agent = agent_with_sets(**{"selector": "pareto", field: name})  # type: ignore[arg-type]
            assert getattr(agent.step_variants(), field) == code
        with pytest.raises(ValueError, match=f"{field} must be one of"):
            MOFQLConfig(**{field: "no-such-rule"})  # type: ignore[arg-type]


def fql_with_values(selector: str, values: list[float], **config: object) -> FQL:
    env = ChoiceEnv(rewards=[(1.0,), (0.0,), (0.4,), (0.2,)])
    agent = FQL(env, FQLConfig(selector=selector, **config), seed=0)  # type: ignore[arg-type]
    agent.q[0] = values
    return agent


def test_fql_epsilon_greedy_picks_the_largest_q_and_breaks_ties_at_random() -> None:
    agent = fql_with_values("epsilon-greedy", [0.1, 0.7, 0.3, -1.0], epsilon=0.0)
    assert set(choices(agent, 40)) == {1}
    agent = fql_with_values("epsilon-greedy", [0.7, 0.1, 0.7, 0.7], epsilon=0.0)
    assert set(choices(agent, 200)) == {0, 2, 3}


def test_fql_softmax_draws_with_the_probabilities_of_4() -> None:
    values = [0.1, 0.7, 0.3, -1.0]
    agent = fql_with_values("softmax", values, tau=3.0)
    cdf = np.cumsum(softmax(np.array(values), 3.0))
    got = []
    for u in np.r_[0.0, cdf[:-1]] + 1e-9:
        agent.draws.uniforms[:] = u
        agent.draws.position[0] = 0
        agent.begin_episode([0.0])
        got.append(int(agent.firing.choice[0]))
    assert got == [0, 1, 2, 3]


def test_direction_greedy_takes_the_actions_of_the_front_toward_its_direction() -> None:
    # Each episode draws a direction; the rule takes the action owning the vector of G*_l
    # chosen for it. Over many episodes that is every action with a vector in G*_l (the
    # directions cover the quarter), never action 2, whose only vector is dominated.
    picks = choices(agent_with_sets("direction-greedy", epsilon=0.0, **FRONT), 300)
    assert set(picks) == {0, 1, 3}


def test_direction_greedy_breaks_ties_between_actions_holding_the_chosen_vector() -> None:
    # At the start every action's set is {0}: all hold the chosen vector, and every action is
    # tried.
    env = ChoiceEnv(rewards=[(1.0, 0.0), (0.0, 1.0), (0.4, 0.4), (0.2, 0.2)])
    agent = MOFQL(env, MOFQLConfig(selector="direction-greedy", epsilon=0.0, **FRONT), seed=0)
    counts = np.bincount(choices(agent, 400), minlength=4)
    assert all(c > 60 for c in counts), counts


def test_direction_greedy_is_deterministic_for_a_seed() -> None:
    from mofql import ReachAvoidEnv

    config = MOFQLConfig(selector="direction-greedy", epochs=6, H=3, **FRONT)
    runs = []
    for _ in range(2):
        agent = MOFQL(ReachAvoidEnv(max_steps=60), config, seed=5)
        agent.compiled_episodes = False  # the step the front preset's tests compile
        history = agent.learn()
        runs.append((agent.q_sets.copy(), agent.counts.copy(), np.array(history.returns)))
    for a, b in zip(runs[0], runs[1], strict=True):
        np.testing.assert_array_equal(a, b)
    other = MOFQL(ReachAvoidEnv(max_steps=60), config, seed=6)
    other.compiled_episodes = False
    other.learn()
    assert not np.array_equal(other.q_sets, runs[0][0])
