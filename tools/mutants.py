"""Hand-made mutants of the rules that decide behaviour, and whether the tests catch each one.

Each mutant is one deliberate mistake in the selection, pruning, tie or update-path code: a
textual change of one place in one source file. For every mutant this copies the checkout to a
temporary folder, applies the change, and runs the tests that guard those rules there, with an
empty numba cache of its own (numba's cache would otherwise serve the unmutated kernels). A
mutant is *killed* when a test fails, and *survives* when all pass. Run from a checkout with
the package's test dependencies installed:

    python tools/mutants.py                 # every mutant (about a minute each)
    python tools/mutants.py --only 3 7      # some of them, by number

It prints a table and the count of survivors; a surviving mutant is either a gap in the tests or
an equivalent change (one that cannot alter any result), and the table says which are known to
be equivalent.
"""

# ruff: noqa: E501 - the table of mutants quotes source lines whole

from __future__ import annotations

import argparse
import ast
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = [
    "tests/kernels/test_selectors.py",
    "tests/golden/test_golden.py",
    "tests/kernels/test_pareto.py",
    "tests/kernels/test_update_paths.py",
    "tests/agents/test_agents.py",
    "tests/kernels/test_plain_step.py",
    "tests/kernels/test_front_targets.py",
    "tests/agents/test_budgets_and_readout.py",
    "tests/agents/test_episode.py",
    "tests/agents/test_reach_avoid.py",
    "tests/agents/test_rank_blended.py",
    "tests/agents/test_plug_points.py",
    "tests/agents/test_random_trees.py",
    "tests/agents/test_tracking.py",
    "tests/agents/test_sparse_table.py",
    "tests/agents/test_options.py",
    "tests/agents/test_flatten.py",
    "tests/agents/test_spaces.py",
    "tests/agents/test_ranges.py",
    "tests/kernels/test_assignment.py",
    "tests/agents/test_placed.py",
]

# (file, scope, original text, mutated text, what the mistake is, known equivalent?). The
# scope is the qualified name of the function or class the change is in ("" for the module's
# own statements): the original is looked for inside it alone (mutated_text).
MUTANTS: list[tuple[str, str, str, str, str, bool]] = [
    (
        "kernels/selectors.py",
        "",
        "    EPSILON_HV: _select_hypervolume,",
        "    EPSILON_HV: _select_cardinality,",
        "the dispatch table runs epsilon-greedy as the cardinality selector",
        False,
    ),
    (
        "kernels/selectors.py",
        "_select_cardinality",
        "        if variants.selector == PARETO:",
        "        if variants.selector >= CARDINALITY:",
        "the cardinality selector scores as the pareto one",
        False,
    ),
    (
        "kernels/selectors.py",
        "cardinalities",
        "            out[owner[i]] += 1.0",
        "            pass",
        "the cardinality count counts nothing",
        False,
    ),
    (
        "kernels/selectors.py",
        "_select_cardinality",
        "scores[a] = 1.0 if scores[a] > 0.0 else 0.0",
        "scores[a] = 1.0 if scores[a] >= 0.0 else 0.0",
        "pareto counts actions with no vector in the front",
        False,
    ),
    (
        "kernels/selectors.py",
        "argmax_random_tie",
        "    pick = min(int(next_uniform(draws) * ties), ties - 1)",
        "    pick = 0 * min(int(next_uniform(draws) * ties), ties - 1)",
        "greedy ties always go to the lowest action",
        False,
    ),
    (
        "kernels/selectors.py",
        "selection_ref",
        "        ref[d] = lo[d] - 0.1 * (hi[d] - lo[d])",
        "        ref[d] = lo[d] - 0.2 * (hi[d] - lo[d])",
        "the selection reference's margin is doubled",
        False,
    ),
    (
        "kernels/selectors.py",
        "selection_ref",
        "            hi[0] = max(hi[0], sets[row, a, c - 1, 0])",
        "            hi[0] = max(hi[0], sets[row, a, 0, 0])",
        "the reference reads the wrong end of a sorted set",
        False,
    ),
    (
        "kernels/selectors.py",
        "_softmax_choice",
        "    softmax_kernel(probs[:n_act], params.tau, scores[:n_act])",
        "    softmax_kernel(probs[:n_act], 1.0, scores[:n_act])",
        "the softmax ignores tau",
        False,
    ),
    (
        "kernels/selectors.py",
        "_select_hypervolume",
        "        if params.use_fixed_ref:",
        "        if False:",
        "a configured selection reference is ignored",
        False,
    ),
    (
        "kernels/selectors.py",
        "epsilon_greedy",
        "    if next_uniform(draws) < epsilon:",
        "    if next_uniform(draws) <= epsilon:",
        "epsilon compared with <= (differs only for a draw of exactly epsilon)",
        True,
    ),
    (
        "kernels/selectors.py",
        "sample_index",
        "        if u < acc:",
        "        if u <= acc:",
        "the inverse-CDF draw takes <= (differs only on a boundary)",
        True,
    ),
    (
        "pareto/crowding.py",
        "pick_later",
        "    take = (b1 < b0) | ((b1 == b0) & (i1 > i0))",
        "    take = (b1 < b0) | ((b1 == b0) & (i1 < i0))",
        "pruning ties between blocks' minima go to the earlier vector",
        False,
    ),
    (
        "pareto/prune2d.py",
        "crowding_xy",
        "    total += (x[n] - x[p]) / spread_x",
        "    total += (x[n] - x[p]) / spread_y",
        "the 2-D crowding distance divides by the wrong spread",
        False,
    ),
    (
        "pareto/prune2d.py",
        "prune_local_xy",
        "        if t == theta and ties > 0:",
        "        if t == theta and ties >= 0:",
        "the one-pass pruning keeps one tied vector too many",
        False,
    ),
    (
        "pareto/prune2d.py",
        "prune_xy",
        "    if 2 * (m - k_max) <= m + 20:",
        "    if 2 * (m - k_max) < m + 20:",
        "the switch between two exact prunings moves by one row",
        True,
    ),
    (
        "pareto/crowding.py",
        "prune_mask",
        "            victim = m - 1\n",
        "            victim = 0\n",
        "n-d pruning of all-infinite rows removes the first, not the last",
        False,
    ),
    (
        "kernels/update.py",
        "_keep_crowding_2d",
        "    prune_sorted_2d(front, front.shape[0], k_max, keep)",
        "    prune_sorted_2d(front, front.shape[0], k_max + 1, keep)",
        "the general path keeps K_max + 1 vectors",
        False,
    ),
    (
        "kernels/update2d.py",
        "cluster_edges_xy",
        "    if not widest < narrowest:\n        return -1\n    return m",
        "    return m",
        "the edge shortcut skips its check that groups are narrower than gaps",
        False,
    ),
    (
        "kernels/update.py",
        "_update_path",
        "        and variants.pairing == PAIR_ROW\n",
        "",
        "literal pairing takes the row-pairing fast path",
        False,
    ),
    (
        "kernels/update2d.py",
        "row_candidates_xy",
        "        if qx + step * (tx[order[0]] - qx) < previous:",
        "        if qx + step * (tx[order[0]] - qx) <= previous:",
        "the in-order check sends touching clusters to the merge (both exact)",
        True,
    ),
    (
        "kernels/step.py",
        "mofql_step",
        "        if terminated:\n            n_targets = terminal_targets(",
        "        if False:\n            n_targets = terminal_targets(",
        "a terminal state bootstraps (either targets)",
        False,
    ),
    (
        "kernels/step.py",
        "terminal_targets",
        "    return 1 if whole_front else q_star.shape[0]",
        "    return 1 if not whole_front else q_star.shape[0]",
        "past a terminal state the angle targets take one row and the whole front H",
        False,
    ),
    (
        "pareto/front2d.py",
        "choose_by_angle_xy",
        "                    if best < 0 or norm > best_norm:",
        "                    if best < 0 or norm >= best_norm:",
        "direction ties of equal norm go to the later row",
        False,
    ),
    (
        "pareto/front2d.py",
        "nondominated_xy",
        "            if y[t] > yb or (y[t] == yb and o[t] < ob):",
        "            if y[t] > yb or (y[t] == yb and o[t] > ob):",
        "duplicate vectors are owned by the highest action",
        False,
    ),
    (
        "kernels/selectors.py",
        "_holder_choice",
        "    return argmax_random_tie(scores, n_act, draws)",
        "    return 0 * argmax_random_tie(scores, n_act, draws)",
        "direction-greedy always takes the first action",
        False,
    ),
    (
        "kernels/selectors.py",
        "_draw_direction",
        "        scratch.direction_angle[0] = next_uniform(draws) * (np.pi / 2)",
        "        scratch.direction_angle[0] = next_uniform(draws) * (np.pi / 4)",
        "direction-greedy draws its directions from half the quarter",
        False,
    ),
    (
        "pareto/front2d.py",
        "global_front_2d",
        "            if head_x[a] > bx or (head_x[a] == bx and head_y[a] > by):",
        "            if head_x[a] > bx or (head_x[a] == bx and head_y[a] >= by):",
        "G* sweep takes the later action on exactly equal heads",
        False,
    ),
    (
        "kernels/update.py",
        "rule_step",
        "        visits = q.visits[row, action] + phi\n",
        "        visits = q.visits[row, action] + 1.0\n",
        "the visit count adds one per update whatever the firing strength",
        False,
    ),
    (
        "kernels/update.py",
        "rule_step",
        "        step = phi * max(params.alpha_floor, alpha / max(visits, 1.0) ** params.visit_power)",
        "        step = phi * (alpha / max(visits, 1.0) ** params.visit_power)",
        "the visit-count step size ignores its floor alpha_end",
        False,
    ),
    (
        "kernels/update.py",
        "nearest_row",
        "        if gap < best_gap:\n            best = i",
        "        if gap <= best_gap:\n            best = i",
        "matched pairing takes the last of equally near vectors",
        False,
    ),
    (
        "kernels/update.py",
        "pair_candidates",
        "                candidates[j, d] = q[i, d] + step * (candidates[j, d] - q[i, d])",
        "                candidates[j, d] = q[0, d] + step * (candidates[j, d] - q[i, d])",
        "matched pairing moves the first vector, not the nearest",
        False,
    ),
    (
        "agents/config.py",
        "schedule_epsilon",
        "    return float(config.epsilon + (config.epsilon_end - config.epsilon) * share)",
        "    return float(config.epsilon + (config.epsilon_end - config.epsilon) * share**2)",
        "the exploration rate falls along a parabola, not a line",
        False,
    ),
    (
        "options.py",
        "_readout_auto",
        '    return "tracking" if facts.deterministic else "monte-carlo"',
        '    return "angle"',
        "readout auto never tracks",
        False,
    ),
    (
        "agents/spaces.py",
        "build_rule_base",
        "        and math.prod(sizes) <= CRISP_MAX_RULES",
        "        and math.prod(sizes) < 0",
        "integer spaces never get crisp partitions by default",
        False,
    ),
    (
        "agents/rollout.py",
        "rollout",
        "        done = bool(terminated or truncated) or steps == max_steps",
        "        done = bool(terminated or truncated)",
        "a step budget does not cut the last episode (the Python rollout)",
        False,
    ),
    (
        "kernels/episode.py",
        "mofql_env_episode",
        "        done = moved != RUNNING or steps == limit",
        "        done = moved != RUNNING",
        "a step budget does not cut the last episode (the compiled episode)",
        False,
    ),
    (
        "envs/game.py",
        "game_step",
        "    if state[STEPS_TAKEN] >= game.max_steps:",
        "    if state[STEPS_TAKEN] > game.max_steps:",
        "the game runs one step past its time limit (its step, compiled and through Python)",
        False,
    ),
    (
        "kernels/episode.py",
        "mofql_env_episode",
        "                disc[k] += discount * reward[k]",
        "                disc[k] += gamma * reward[k]",
        "the compiled episode's discounted return discounts every step by gamma once",
        False,
    ),
    (
        "envs/game.py",
        "wrap",
        "    elif r <= -math.pi:",
        "    elif r < -math.pi:",
        "the compiled wrap leaves -pi at -pi instead of mapping it to pi",
        False,
    ),
    (
        "envs/game.py",
        "game_move",
        "    pose[1] = min(max(y, 0.0), game.field_size)",
        "    pose[1] = max(y, 0.0)",
        "the compiled game no longer clamps y to the top edge of the field",
        False,
    ),
    (
        "kernels/qtable.py",
        "front_targets_2d",
        "                    cx[n] = out[i, 0] + s * fx[j]",
        "                    cx[n] = out[i, 0] + fx[j]",
        "the two-objective front targets add a later rule's front unweighted",
        False,
    ),
    (
        "kernels/qtable.py",
        "front_targets_2d",
        "                cx[n] = s * fx[j]\n",
        "                cx[n] = fx[j]\n",
        "the two-objective front targets take the first rule's front unweighted",
        False,
    ),
    (
        "kernels/update.py",
        "_store_pruned_2d",
        "    kept = prune_xy(front.x, front.y, k, k_max, work)\n    store_kept_2d(",
        "    kept = prune_xy(front.x, front.y, k, k_max + 1, work)\n    store_kept_2d(",
        "matched and rank pairing keep one vector more than K_max",
        False,
    ),
    (
        "pareto/nd.py",
        "_lex_before",
        "            return a > b\n    return i < j",
        "            return a > b\n    return i > j",
        "the lexicographic sort puts the later of two equal rows first (ties not in input order)",
        False,
    ),
    (
        "pareto/crowding.py",
        "_radix_order",
        "values[i] = 0.0 if v == 0.0 else v",
        "values[i] = v",
        "the radix sort keys -0.0 below 0.0 instead of tying them",
        False,
    ),
    (
        "agents/fql.py",
        "FQL._learning_reward",
        "        self._reward[0] = total\n",
        "        self._reward[0] = float(self.weights @ reward)\n",
        "weighted-sum FQL scalarises by numpy's BLAS dot again (fused or not by the CPU)",
        False,
    ),
    (
        "kernels/update.py",
        "paired_rows",
        "            rows[order[r]] = (2 * r * (c - 1) + (h - 1)) // (2 * (h - 1))",
        "            rows[order[r]] = (2 * r * (c - 1) + (h - 2)) // (2 * (h - 1))",
        "rank pairing rounds a half rank down instead of up",
        False,
    ),
    (
        "kernels/update.py",
        "paired_rows",
        "            keys[j] = y[j, 0]",
        "            keys[j] = y[j, 1]",
        "rank pairing ranks the targets by objective 2 (the reverse order along the front)",
        False,
    ),
    (
        "kernels/update.py",
        "_update_blended",
        "                error[j, d] -= strength[e] * s[rows[e, j], d]",
        "                error[j, d] -= s[rows[e, j], d]",
        "the blended TD error blends the paired vectors without their firing strengths",
        False,
    ),
    (
        "kernels/update.py",
        "_update_blended",
        "        steps[e] = rule_step(q, row, action, strength[e], params)",
        "        steps[e] = rule_step(q, row, action, 1.0, params)",
        "the blended TD error's step ignores the rule's firing strength",
        False,
    ),
    (
        "options.py",
        "_pairing_auto",
        'return "matched" if facts.deterministic or facts.n_objectives != 2 else "rank"',
        'return "rank" if facts.deterministic or facts.n_objectives != 2 else "matched"',
        "pairing auto takes rank pairing on deterministic transitions and matched on random ones",
        False,
    ),
    (
        "options.py",
        "_td_error_auto",
        '    if pairing == "rank" or (not facts.crisp and pairing in ONE_PER_TARGET_PAIRINGS):',
        "    if False:",
        "td_error auto never blends",
        False,
    ),
    (
        "agents/base.py",
        "FuzzyAgent.alpha",
        "        self._rates[ALPHA] = value",
        "        self._rates[EPSILON] = value",
        "the agent writes the episode's learning rate where the step reads the exploration rate",
        False,
    ),
    (
        "kernels/step.py",
        "fql_step",
        "        q[index[e], choice[e]] += params.rates[ALPHA] * td_error * strength[e]",
        "        q[index[e], choice[e]] += params.rates[ALPHA + 1] * td_error * strength[e]",
        "FQL's update steps by the exploration rate instead of the learning rate",
        False,
    ),
    (
        "kernels/layouts.py",
        "q_row",
        "    q.used[0] = row + 1",
        "    q.used[0] = row",
        "a layout that allocates rows on visit gives every new rule the same row",
        False,
    ),
    (
        "kernels/layouts.py",
        "q_row",
        "    if not write:\n        return 0",
        "    if not write:\n        return 1",
        "an unvisited rule is read at the first allocated row instead of the initial {0}",
        False,
    ),
    (
        "agents/resolve.py",
        "resolve",
        "            values[name] = value\n        k_max = recorded",
        "            pass\n        k_max = recorded",
        "a loaded model ignores the resolution it records",
        False,
    ),
    (
        "kernels/step.py",
        "mofql_step",
        "    if firing.count[0] == NOT_STARTED:\n        draw_direction(",
        "    if firing.count[0] == NOT_STARTED + 1:\n        draw_direction(",
        "an episode's start draws no direction (and runs the update over no rules)",
        False,
    ),
    (
        "kernels/episode.py",
        "mofql_env_episode",
        "        start_episode(state.firing)",
        "        state.firing.count[0] = 0",
        "the compiled episode starts as a step from no rules (no direction drawn)",
        False,
    ),
    (
        "options.py",
        "_step_size_auto",
        '    return "constant" if facts.crisp and facts.deterministic else "visits"',
        '    return "visits"',
        "a crisp deterministic table averages its targets (no exact set backup)",
        False,
    ),
    (
        "options.py",
        "_step_size_auto",
        '    return "constant" if facts.crisp and facts.deterministic else "visits"',
        '    return "constant" if facts.deterministic else "visits"',
        "fuzzy tables of deterministic envs step at alpha_0 throughout",
        False,
    ),
    (
        "agents/mofql.py",
        "MOFQL._widen_full_sets",
        "        if int(self.counts.max()) < k_max:",
        "        if int(self.counts.max()) <= k_max:",
        "a full set (which may have been cut) does not widen the sets",
        False,
    ),
    (
        "agents/resolve.py",
        "resolve",
        '        k_max = recorded.get("K_max", config.K_max)',
        "        k_max = config.K_max",
        "a loaded model ignores the K_max it records",
        False,
    ),
    (
        "kernels/qtable.py",
        "nearest_action",
        "            if gap < best_gap:",
        "            if gap <= best_gap:",
        "tracking's choice breaks ties toward the higher action",
        False,
    ),
    (
        "kernels/layouts.py",
        "q_row",
        "    if q.used.shape[0] == 2:",
        "    if q.used.shape[0] == 3:",
        "a hashed map is read as a map with an entry per rule",
        False,
    ),
    (
        "kernels/layouts.py",
        "hashed_row",
        "        return 0",
        "        return 1",
        "a rule not yet updated reads the first updated rule's sets instead of {0}",
        False,
    ),
    (
        "agents/qtables.py",
        "auto_layout",
        'return "dense" if not crisp or (dense <= DENSE_MEMORY and not grows) else "sparse"',
        'return "dense" if not crisp and (dense <= DENSE_MEMORY and not grows) else "sparse"',
        "auto makes every crisp table sparse and fuzzy ones dense only when small",
        False,
    ),
    (
        "agents/qtables.py",
        "SparseQTable._keep",
        "        self._counts[:used] = counts\n",
        "",
        "a sparse table made larger (or read back) forgets how many vectors its sets hold",
        False,
    ),
    (
        "agents/policy.py",
        "first_of_each",
        "        out[i] = first.setdefault(np.ascontiguousarray(row + 0.0).tobytes(), i)",
        "        out[i] = first.get(np.ascontiguousarray(row + 0.0).tobytes(), i)",
        "policies sharing a return are each named their own first, so the front counts them twice",
        False,
    ),
    (
        "agents/qtables.py",
        "widened_k_max",
        "    return _largest_fitting(rows, n_actions, n_objectives, k_max + 1, 2 * k_max)",
        "    return _largest_fitting(rows, n_actions, n_objectives, k_max + 1, k_max + 1)",
        "full sets widen by one vector, not twice as many",
        False,
    ),
    (
        "agents/qtables.py",
        "auto_layout",
        '    return "dense" if not crisp or (dense <= DENSE_MEMORY and not grows) else "sparse"',
        '    return "dense" if not crisp or dense <= DENSE_MEMORY else "sparse"',
        "sets that grow widen a dense table's every rule, visited or not",
        False,
    ),
    (
        "agents/resolve.py",
        "sets_grow",
        "    return crisp and is_deterministic(env)",
        "    return is_deterministic(env)",
        "the sets of fuzzy tables widen (they are approximations, kept at 30)",
        False,
    ),
    (
        "agents/qtables.py",
        "SparseQTable.mean_count",
        "        return (int(self.counts[1:].sum()) + never) / sets",
        "        return int(self.counts.sum()) / self.counts.size",
        "a sparse table's mean set size counts the rows in use alone",
        False,
    ),
    (
        "options.py",
        "_readout_auto",
        '    return "tracking" if facts.deterministic else "monte-carlo"',
        '    return "tracking"',
        "readout auto tracks noisy transitions one episode per target",
        False,
    ),
    (
        "agents/tracking.py",
        "evaluate_monte_carlo",
        "    kept = np.flatnonzero(first & nondominated_mask(returns))",
        "    kept = np.flatnonzero(first)",
        "the Monte-Carlo readout keeps dominated candidates",
        False,
    ),
    (
        "agents/tracking.py",
        "evaluate_monte_carlo",
        "        np.mean([_track_in(agent, g, probe, MAX_STEPS, seed)[0] for seed in seeds], axis=0)",
        "        np.mean([_track_in(agent, g, probe, MAX_STEPS, None)[0] for seed in seeds], axis=0)",
        "the tracked candidates' episodes are not seeded (no common random numbers)",
        False,
    ),
    (
        "agents/policy.py",
        "bound_reference",
        "    width = np.where(np.isfinite(span) & (span > 0), span, np.maximum(np.abs(low), 1.0))",
        "    width = np.where(np.isfinite(span), span, np.maximum(np.abs(low), 1.0))",
        "a reward of no range gets no reference margin",
        False,
    ),
    (
        "agents/policy.py",
        "bound_reference",
        "    return np.asarray(bound - margin * np.where(np.isfinite(low), width, 0.0), dtype=np.float64)",
        "    return np.asarray(bound + margin * np.where(np.isfinite(low), width, 0.0), dtype=np.float64)",
        "the reference margin lies above the lowest return",
        False,
    ),
    (
        "agents/flatten.py",
        "_values",
        "        out.extend(flags.astype(np.float64).tolist())",
        "        out.extend(bits.astype(np.float64).tolist())",
        "a count in a MultiBinary entry is passed on as the count",
        False,
    ),
    (
        "agents/qtables.py",
        "auto_k_max",
        "    return table[min(max(n_objectives, min(table)), max(table))]",
        "    return FUZZY_K_MAX",
        "fuzzy sets keep 30 vectors whatever the objectives",
        False,
    ),
    (
        "agents/spaces.py",
        "build_actions",
        "    axes = [np.linspace(lo, hi, 3) for lo, hi in zip(low, high, strict=True)]",
        "    axes = [np.linspace(lo, hi, 2) for lo, hi in zip(low, high, strict=True)]",
        "a Box action of several values loses its middles",
        False,
    ),
    (
        "agents/ranges.py",
        "find_action_ranges",
        "            found[i][side] = (min if sign < 0 else max)(found[i][side], end)",
        "            found[i][side] = (max if sign < 0 else min)(found[i][side], end)",
        "an action range ends at the state that clips soonest, not the latest",
        False,
    ),
    (
        "agents/ranges.py",
        "_saturation",
        "        if outcome(mid) == outcomes[last]:",
        "        if outcome(mid) != outcomes[last]:",
        "the bisection of an action's saturation goes the wrong way",
        False,
    ),
    (
        "agents/ranges.py",
        "find_observation_ranges",
        "        lo = float(low[i]) if np.isfinite(low[i]) else float(column.min())",
        "        lo = float(column.min())",
        "an observation range drops its finite bound for the lowest value seen",
        False,
    ),
    (
        "agents/ranges.py",
        "find_action_ranges",
        "        if found[i][0 if sign < 0 else 1] == base:  # never responded: no range to lay values over",
        "        if False:  # never responded: no range to lay values over",
        "an action the environment ignores gets an empty range",
        False,
    ),
    (
        "kernels/assignment.py",
        "least_cost_assignment",
        "                    if reduced < min_reduced[j]:",
        "                    if reduced <= min_reduced[j]:",
        "the assignment's path search takes the last of equal reduced costs",
        False,
    ),
    (
        "kernels/assignment.py",
        "least_cost_assignment",
        "                    u[row_of_col[j]] += delta",
        "                    u[row_of_col[j]] -= delta",
        "the assignment's row potentials move the wrong way",
        False,
    ),
    (
        "kernels/assignment.py",
        "assigned_rows",
        "    repeats = (h + c - 1) // c",
        "    repeats = max(1, h // c)",
        "a vector's share of the targets is rounded down",
        False,
    ),
    (
        "kernels/assignment.py",
        "assigned_rows",
        "        rows[j] = cols[j] // repeats",
        "        rows[j] = cols[j] % c",
        "a column is read as the wrong vector's copy",
        False,
    ),
    (
        "kernels/update.py",
        "_rows_path",
        "    return _assigned_rows if variants.pairing == PAIR_ASSIGNMENT else _nearest_or_ranked_rows",
        "    return _assigned_rows if variants.pairing == PAIR_MATCHED else _nearest_or_ranked_rows",
        "assignment pairing runs as matched pairing, and matched as assignment",
        False,
    ),
    (
        "options.py",
        "_td_error_auto",
        '    if pairing == "rank" or (not facts.crisp and pairing in ONE_PER_TARGET_PAIRINGS):',
        '    if pairing == "rank" or pairing in ONE_PER_TARGET_PAIRINGS:',
        "td_error auto blends on crisp tables too",
        False,
    ),
    (
        "options.py",
        "_td_error_auto",
        '    if pairing == "rank" or (not facts.crisp and pairing in ONE_PER_TARGET_PAIRINGS):',
        '    if pairing == "rank":',
        "td_error auto blends with rank pairing alone, not on a fuzzy table's matched pairing",
        False,
    ),
    (
        "fuzzy/placed.py",
        "fire_placed",
        "        while pos > 0 and strength[pos - 1] > s:",
        "        while pos > 0 and strength[pos - 1] >= s:",
        "placed rules at equal distances fire in reverse rule order",
        False,
    ),
    (
        "fuzzy/placed.py",
        "fire_placed",
        "    if grid.placing[0] != 0 and placed < centres.shape[0] and strength[0] > grid.radius2:",
        "    if placed < centres.shape[0] and strength[0] > grid.radius2:",
        "reading a policy out places rules as learning does",
        False,
    ),
    (
        "options.py",
        "_targets_auto",
        '    return "angle" if facts.placed and facts.n_objectives > 2 else "front"',
        '    return "angle" if facts.placed else "front"',
        "targets auto takes the lines on placed rules with two objectives too",
        False,
    ),
    (
        "options.py",
        "_targets_auto",
        '    return "angle" if facts.placed and facts.n_objectives > 2 else "front"',
        '    return "angle" if facts.n_objectives > 2 else "front"',
        "targets auto takes the lines on every table beyond two objectives",
        False,
    ),
]


def _squeezed(text: str) -> tuple[str, list[int]]:
    """``text`` without whitespace, and the position in ``text`` of each character kept."""
    kept = [(i, c) for i, c in enumerate(text) if not c.isspace()]
    return "".join(c for _, c in kept), [i for i, _ in kept]


def scope_lines(text: str, scope: str) -> list[tuple[int, int]]:
    """The first and last line (1-based) of each function or class whose qualified name is
    ``scope`` (``"Class.method"``, ``"outer.inner"``; a property's getter and setter share
    one), none where there is none; the whole text for ``""``."""
    if not scope:
        return [(1, text.count("\n") + 1)]
    nodes: list[ast.AST] = [ast.parse(text)]
    for name in scope.split("."):
        nodes = [
            child
            for node in nodes
            for child in ast.iter_child_nodes(node)
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
            and child.name == name
        ]
    return [(n.lineno, n.end_lineno or n.lineno) for n in nodes if isinstance(n, ast.stmt)]


def mutated_text(text: str, scope: str, old: str, new: str) -> tuple[str | None, int]:
    """``text`` with the mutant applied inside ``scope``, and how many places there matched
    (the text is None unless exactly one did; -1 matches: no such scope).

    The scope, a function or class found by name in the syntax tree, anchors the mutant: the
    function may move, and the rest of the file change, without retiring it. Inside it the
    original is looked for as written; a one-line original that is not found so is looked for
    again with all whitespace ignored, so that a formatter that reflows a statement over
    several lines (or joins them) does not retire the mutant either; the mutated line then
    replaces the matched span, its own indentation dropped. A mutant of several lines must
    match as written (its indentation is its meaning).
    """
    ranges = scope_lines(text, scope)
    if not ranges:
        return None, -1
    all_lines = text.split("\n")
    results = []
    for first, last in ranges:
        changed, count = _mutated("\n".join(all_lines[first - 1 : last]), old, new)
        results.append((first, last, changed, count))
    total = sum(count for *_, count in results)
    hits = [r for r in results if r[2] is not None]
    if total != 1 or len(hits) != 1:
        return None, total
    first, last, changed, _ = hits[0]
    return "\n".join([*all_lines[: first - 1], str(changed), *all_lines[last:]]), 1


def _mutated(text: str, old: str, new: str) -> tuple[str | None, int]:
    count = text.count(old)
    if count == 1:
        return text.replace(old, new), 1
    if count or "\n" in old.strip() or "\n" in new.strip():
        return None, count
    squeezed, where = _squeezed(text)
    pattern, _ = _squeezed(old)
    count = squeezed.count(pattern)
    if count != 1 or not pattern:
        return None, count
    start = squeezed.index(pattern)
    begin, end = where[start], where[start + len(pattern) - 1] + 1
    return text[:begin] + new.strip() + text[end:], 1


def run_mutant(k: int, timeout: float) -> tuple[str, float]:
    path, scope, old, new, _, _ = MUTANTS[k]
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "repo"
        shutil.copytree(ROOT / "src", copy / "src", ignore=shutil.ignore_patterns("__pycache__"))
        # The tests import from benchmarks/ too (the golden 3-objective environment).
        for folder in ("tests", "benchmarks"):
            shutil.copytree(
                ROOT / folder, copy / folder, ignore=shutil.ignore_patterns("__pycache__")
            )
        shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
        target = copy / "src" / "mofql" / path
        mutated, matches = mutated_text(target.read_text(), scope, old, new)
        if mutated is None:
            return f"not applied ({matches} matches)", 0.0
        target.write_text(mutated)
        env = {
            **os.environ,
            "PYTHONPATH": str(copy / "src"),
            "NUMBA_CACHE_DIR": str(Path(tmp) / "numba-cache"),
        }
        t0 = time.perf_counter()
        # pytest in a process group of its own: on a timeout or Ctrl-C the whole group goes,
        # its xdist workers too (a mutant that makes a kernel loop forever would otherwise
        # leave them running).
        proc = subprocess.Popen(
            [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *TESTS],
            cwd=copy, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )  # fmt: skip
        try:
            stdout, _ = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            return "killed (timeout)", time.perf_counter() - t0
        except BaseException:
            os.killpg(proc.pid, signal.SIGKILL)
            raise
        seconds = time.perf_counter() - t0
        if proc.returncode == 0:
            return "SURVIVED", seconds
        failed = [line for line in stdout.splitlines() if line.startswith("FAILED")]
        return ("killed: " + failed[0][7:].split(" - ")[0]) if failed else "killed", seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", type=int, nargs="*", help="mutant numbers (default: all)")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant")
    args = parser.parse_args()
    chosen = args.only if args.only else list(range(len(MUTANTS)))
    print("| # | mutant | equivalent? | outcome | s |\n| ---: | --- | --- | --- | ---: |")
    survived = []
    for k in chosen:
        outcome, seconds = run_mutant(k, args.timeout)
        path, _, _, _, what, equivalent = MUTANTS[k]
        print(f"| {k} | {path}: {what} | {'yes' if equivalent else 'no'} | {outcome} | "
              f"{seconds:.0f} |", flush=True)  # fmt: skip
        if outcome == "SURVIVED":
            survived.append((k, equivalent))
    gaps = [k for k, equivalent in survived if not equivalent]
    print(f"\n{len(chosen)} mutants, {len(chosen) - len(survived)} killed, {len(survived)} "
          f"survived ({len(survived) - len(gaps)} known equivalent; gaps: {gaps or 'none'})")  # fmt: skip


if __name__ == "__main__":
    main()
