"""The options registry (mofql.options): what the configs accept, how "auto" resolves, the
codes the kernels branch on, and the flags and messages of the command line."""

from __future__ import annotations

import pytest

from mofql import MOFQL, MOFQLConfig
from mofql.agents.config import STEP_SIZES, FQLConfig
from mofql.agents.policy import EXTRACTIONS
from mofql.agents.resolve import resolve, sets_grow
from mofql.cli import CONFIG_FLAGS, main, train_message
from mofql.kernels import qtable, selectors, update
from mofql.options import AUTO, FQL_OPTIONS, MOFQL_OPTIONS, EnvFacts, OptionError
from toy_envs import ChoiceEnv, LineEnv, NoisyFork, TreasureChain


def test_every_option_names_its_values_once_with_codes_in_order() -> None:
    for options in (MOFQL_OPTIONS, FQL_OPTIONS):
        for field, option in options.items():
            assert option.field == field
            assert len(set(option.values)) == len(option.values) and AUTO not in option.values
            assert dict(option.codes) == {v: k for k, v in enumerate(option.values)}
            assert (AUTO in option.choices) == (option.auto is not None)
            assert (option.auto_doc is not None) == (option.auto is not None)


def test_an_auto_without_its_words_is_refused() -> None:
    from mofql.options import Option

    with pytest.raises(ValueError, match="option pairing: give auto and auto_doc together"):
        Option("pairing", None, "TD pairing", {"row": "r"}, auto=lambda facts, config: "row")


def test_the_kernels_branch_on_the_registrys_codes() -> None:
    assert dict(selectors.SELECTOR_CODES) == dict(MOFQL_OPTIONS["selector"].codes)
    assert dict(selectors.FQL_SELECTOR_CODES) == dict(FQL_OPTIONS["selector"].codes)
    assert dict(update.PAIRING_CODES) == dict(MOFQL_OPTIONS["pairing"].codes)
    assert dict(update.TD_ERROR_CODES) == dict(MOFQL_OPTIONS["td_error"].codes)
    assert dict(update.PRUNING_CODES) == dict(MOFQL_OPTIONS["pruning"].codes)
    assert dict(qtable.TARGET_CODES) == dict(MOFQL_OPTIONS["targets"].codes)
    # Every selector code has its kernel.
    assert set(selectors.SELECTION_KERNELS) == set(selectors.SELECTOR_CODES.values())


def test_the_python_side_implements_every_value() -> None:
    assert tuple(EXTRACTIONS) == MOFQL_OPTIONS["extraction"].values
    assert tuple(STEP_SIZES) == MOFQL_OPTIONS["step_size"].values
    assert set(FQL_OPTIONS["step_size"].values) <= set(STEP_SIZES)


@pytest.mark.parametrize(
    ("facts", "pairing", "td_error", "readout"),
    [
        (EnvFacts(deterministic=True, fixed_start=True, n_objectives=2, crisp=True), "matched",
         "own", "tracking"),
        (EnvFacts(deterministic=True, fixed_start=True, n_objectives=2), "matched", "blended",
         "tracking"),
        (EnvFacts(deterministic=True, fixed_start=False, n_objectives=2), "matched", "blended",
         "angle"),
        (EnvFacts(deterministic=False, fixed_start=True, n_objectives=2), "rank", "blended",
         "monte-carlo"),
        (EnvFacts(deterministic=False, fixed_start=True, n_objectives=2, crisp=True), "rank",
         "blended", "monte-carlo"),
        (EnvFacts(deterministic=False, fixed_start=False, n_objectives=3), "matched", "blended",
         "angle"),
        (EnvFacts(deterministic=False, fixed_start=False, n_objectives=3, crisp=True), "matched",
         "own", "angle"),
    ],
)  # fmt: skip
def test_auto_resolves_from_what_is_known_of_the_environment(
    facts: EnvFacts, pairing: str, td_error: str, readout: str
) -> None:
    values = {name: AUTO for name in ("pairing", "td_error", "readout")}
    for name in values:  # in the registry's order, as resolve() does
        values[name] = MOFQL_OPTIONS[name].resolve(values[name], facts, values)
    assert values == {"pairing": pairing, "td_error": td_error, "readout": readout}
    # A value that is not "auto" is kept as given; a pairing of many vectors per target keeps
    # each rule's own error (the blended one needs one vector per target).
    assert MOFQL_OPTIONS["pairing"].resolve("row", facts, values) == "row"
    assert MOFQL_OPTIONS["td_error"].resolve(AUTO, facts, {"pairing": "row"}) == "own"


@pytest.mark.parametrize(
    ("placed", "n_objectives", "targets"),
    [(False, 2, "front"), (False, 3, "front"), (True, 2, "front"), (True, 3, "angle"),
     (True, 4, "angle")],
)  # fmt: skip
def test_targets_auto_takes_the_lines_on_placed_rules_beyond_two_objectives(
    placed: bool, n_objectives: int, targets: str
) -> None:
    for crisp, deterministic in ((False, True), (False, False), (True, True)):
        facts = EnvFacts(deterministic=deterministic, fixed_start=True,
                         n_objectives=n_objectives, crisp=crisp, placed=placed)  # fmt: skip
        assert MOFQL_OPTIONS["targets"].resolve(AUTO, facts, {}) == targets
        assert MOFQL_OPTIONS["targets"].resolve("front", facts, {}) == "front"


def test_resolve_gives_the_config_the_agent_runs() -> None:
    given = MOFQLConfig(pairing=AUTO, td_error=AUTO, readout=AUTO, gamma=0.5)
    chain = resolve(given, TreasureChain(), crisp=True)  # fixed start, deterministic
    assert (chain.pairing, chain.td_error, chain.readout) == ("matched", "own", "tracking")
    assert chain.gamma == 0.5 and given.pairing == AUTO  # the rest as given, the given kept
    line = resolve(given, LineEnv())  # declares nothing; probed: random start, deterministic
    assert (line.pairing, line.td_error, line.readout) == ("matched", "blended", "angle")
    fork = resolve(given, NoisyFork())  # probed: fixed start, noisy transitions
    assert (fork.pairing, fork.td_error, fork.readout) == ("rank", "blended", "monte-carlo")
    agent = MOFQL(NoisyFork(), given)
    assert agent.config == given and agent.resolved == fork
    assert agent.step_variants().blended and agent.pairing() == "rank"
    # K_max "auto" starts at 30; on a crisp deterministic table the sets then grow.
    auto = MOFQLConfig(K_max=AUTO)
    assert resolve(auto, TreasureChain(), crisp=True).K_max == 30
    assert sets_grow(auto, TreasureChain(), crisp=True)
    assert not sets_grow(auto, TreasureChain()) and not sets_grow(auto, NoisyFork(), crisp=True)
    assert not sets_grow(MOFQLConfig(K_max=40), TreasureChain(), crisp=True)
    assert sets_grow(auto, NoisyFork(), {"K_max": 60, "K_max_grows": True})  # as recorded
    assert not sets_grow(auto, TreasureChain(), {"K_max": 257}, crisp=True)  # older models
    with pytest.raises(ValueError, match="K_max_grows must be true or false"):
        sets_grow(auto, TreasureChain(), {"K_max": 60, "K_max_grows": "yes"})


def test_what_an_environment_cannot_take_is_refused_by_field() -> None:
    with pytest.raises(OptionError, match="readout 'tracking' needs an environment") as err:
        MOFQL(LineEnv(), MOFQLConfig(readout="tracking"))
    assert err.value.field == "readout"
    with pytest.raises(OptionError, match="pairing 'rank' orders the vectors") as err:
        MOFQL(ChoiceEnv(rewards=((1.0, 0.0, 0.0), (0.0, 1.0, 0.5))), MOFQLConfig(pairing="rank"))
    assert err.value.field == "pairing"


@pytest.mark.parametrize(
    ("config", "field"),
    [
        (lambda: MOFQLConfig(K_max=0), "K_max"),
        (lambda: MOFQLConfig(selector="greedy"), "selector"),
        (lambda: MOFQLConfig(alpha_0=0.1, alpha_end=0.2), "alpha_end"),
        (lambda: MOFQLConfig(td_error="blended", pairing="row"), "td_error"),
        (lambda: MOFQLConfig(selection_ref=(0.0, float("nan"))), "selection_ref[1]"),
        (lambda: FQLConfig(selector="hypervolume-softmax"), "selector"),
    ],
)
def test_a_refused_config_value_names_its_field(config: object, field: str) -> None:
    with pytest.raises(OptionError) as err:
        config()  # type: ignore[operator]
    assert err.value.field == field and str(err.value).startswith(field)


def test_the_command_line_takes_its_flags_and_help_from_the_registry(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    flags = {flag: field for flag, field, _, _ in CONFIG_FLAGS}
    for field, option in MOFQL_OPTIONS.items():
        if option.flag is None:
            continue
        assert flags[option.flag] == field
        row = next(row for row in CONFIG_FLAGS if row[0] == option.flag)
        resolves = "" if option.auto_doc is None else f"; auto: {option.auto_doc}"
        assert row[3] == f"{option.summary}: {', '.join(option.choices)}{resolves}"
        assert option.flag in help_text and ", ".join(option.choices) in help_text


def test_the_flag_follows_the_field_where_its_name_differs() -> None:
    with pytest.raises(OptionError) as err:
        MOFQLConfig(K_max=0)
    assert train_message(err.value) == "K_max (--kmax) must be >= 1, got 0"
    with pytest.raises(OptionError) as err:
        MOFQLConfig(gamma=2.0)
    assert train_message(err.value) == "gamma must lie in [0, 1], got 2.0"
    with pytest.raises(OptionError) as err:
        MOFQLConfig(alpha_0=0.0)
    assert train_message(err.value) == "alpha_0 (--alpha0) must lie in (0, 1], got 0.0"
