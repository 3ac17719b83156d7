"""The CLI's defaults and choices are the options objects' own, every option says what
it does, and an Alchemy flag mlncla does not read is an error naming it."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterator

import pytest

from mlncla.cli import build_parser, main
from mlncla.grounding import GroundingOptions
from mlncla.inference import InferenceOptions
from mlncla.knowledge import LearnerConfig
from mlncla.learning import LearningOptions
from mlncla.options import OneOf, rules_of
from mlncla.service import ServiceOptions
from mlncla.store import StoreOptions
from mlncla.structure import StructureOptions


def _parsers(
    parser: argparse.ArgumentParser, name: str = "mlncla"
) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {sub_name}")


def _arguments() -> Iterator[tuple[str, argparse.Action]]:
    for name, parser in _parsers(build_parser()):
        for action in parser._actions:
            if not isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
                yield name, action


# Options that must come from an options object (a flag added by hand would pass unseen).
BACKED = {
    ("mlncla infer", "--method"): (InferenceOptions, "method"),
    ("mlncla infer", "--samples"): (InferenceOptions, "samples"),
    ("mlncla infer", "--chains"): (InferenceOptions, "chains"),
    ("mlncla infer", "--burn-in"): (InferenceOptions, "burn_in"),
    ("mlncla infer", "--seed"): (InferenceOptions, "seed"),
    ("mlncla infer", "--exact-max-atoms"): (InferenceOptions, "exact_max_atoms"),
    ("mlncla infer", "--exact-max-table"): (InferenceOptions, "exact_max_table"),
    ("mlncla infer", "--strict"): (InferenceOptions, "strict"),
    ("mlncla infer", "--max-ground-literals"): (GroundingOptions, "max_literals"),
    ("mlncla infer", "--max-ground-atoms"): (GroundingOptions, "max_atoms"),
    ("mlncla learn", "--method"): (LearningOptions, "method"),
    ("mlncla learn", "--optimizer"): (LearningOptions, "optimizer"),
    ("mlncla learn", "--prior-stdev"): (LearningOptions, "prior_stdev"),
    ("mlncla learn", "--prior-mean"): (LearningOptions, "prior_mean"),
    ("mlncla learn", "--max-iterations"): (LearningOptions, "max_iterations"),
    ("mlncla learn", "--multiple-databases"): (LearningOptions, "separate_databases"),
    ("mlncla learn", "--max-ground-atoms"): (LearningOptions, "max_ground_atoms"),
    ("mlncla learn", "--blas-threads"): (LearningOptions, "blas_threads"),
    ("mlncla learn-structure", "--beam-size"): (StructureOptions, "beam_size"),
    ("mlncla learn-structure", "--penalty"): (StructureOptions, "penalty"),
    ("mlncla learn-structure", "--max-vars"): (StructureOptions, "max_variables"),
    ("mlncla learn-structure", "--max-literals"): (StructureOptions, "max_literals"),
    ("mlncla learn-structure", "--min-weight"): (StructureOptions, "min_weight"),
    ("mlncla learn-structure", "--max-clauses"): (StructureOptions, "max_clauses"),
    ("mlncla learn-structure", "--max-scored"): (StructureOptions, "max_scored"),
    ("mlncla learn-structure", "--folds"): (StructureOptions, "folds"),
    ("mlncla learn-structure", "--seed"): (StructureOptions, "seed"),
    ("mlncla learn-structure", "--discriminative"): (StructureOptions, "discriminative"),
    ("mlncla kb init", "--strategy"): (LearnerConfig, "strategy"),
    ("mlncla kb init", "--query"): (LearnerConfig, "query"),
    ("mlncla kb init", "--count-mode"): (LearnerConfig, "count_mode"),
    ("mlncla kb init", "--structure-threshold"): (LearnerConfig, "structure_threshold"),
    ("mlncla kb init", "--structure-min-atoms"): (LearnerConfig, "structure_min_atoms"),
    ("mlncla kb init", "--structure-max-scored"): (LearnerConfig, "structure_max_scored"),
    ("mlncla kb init", "--prior-mean"): (LearnerConfig, "prior_mean"),
    ("mlncla kb init", "--prior-stdev"): (LearnerConfig, "prior_stdev"),
    ("mlncla kb init", "--unit-clauses"): (LearnerConfig, "unit_clauses"),
    ("mlncla kb init", "--training"): (LearnerConfig, "training"),
    ("mlncla kb learn", "--wait"): (StoreOptions, "timeout"),
    ("mlncla kb query", "--max-ground-atoms"): (GroundingOptions, "max_atoms"),
    ("mlncla serve", "--max-body"): (ServiceOptions, "max_body_bytes"),
    ("mlncla serve", "--retries"): (StoreOptions, "retries"),
    ("mlncla serve", "--query-cache"): (ServiceOptions, "query_cache"),
    ("mlncla serve", "--workers"): (ServiceOptions, "workers"),
    ("mlncla serve", "--query-timeout"): (ServiceOptions, "query_timeout"),
    ("mlncla serve", "--step-timeout"): (ServiceOptions, "step_timeout"),
    ("mlncla serve", "--max-timeout"): (ServiceOptions, "max_timeout"),
    ("mlncla serve", "--max-ground-literals"): (ServiceOptions, "max_ground_literals"),
    ("mlncla serve", "--max-ground-atoms"): (ServiceOptions, "max_ground_atoms"),
    ("mlncla serve", "--shutdown-timeout"): (ServiceOptions, "shutdown_timeout"),
}


def _flag(action: argparse.Action) -> str:
    return next((s for s in action.option_strings if s.startswith("--")), action.dest)


def test_every_cli_default_is_the_options_default() -> None:
    found = {}
    for command, action in _arguments():
        key = (command, _flag(action))
        if key in BACKED:
            found[key] = action
    assert sorted(set(BACKED) - set(found)) == []
    for key, action in found.items():
        owner, name = BACKED[key]
        assert getattr(action, "option_source", None) == (owner, name), key
        expected = getattr(owner(), name)  # the options object's own default
        given = tuple(action.default) if isinstance(action.default, list) else action.default
        assert given == expected, f"{key}: CLI default {action.default!r} != {expected!r}"
        rule = rules_of(owner).get(name)
        if isinstance(rule, OneOf) and action.choices is not None:
            assert list(action.choices) == [v for v in rule.values if v is not None], key


def test_every_option_has_help_text() -> None:
    missing = [
        f"{command} {_flag(action)}"
        for command, action in _arguments()
        if not (action.help or "").strip() and action.help != argparse.SUPPRESS
    ]
    assert missing == []


@pytest.mark.parametrize(
    ("argv", "flag", "advice"),
    [
        (["infer", "m.mln", "-q", "P", "-maxSeconds", "10"], "-maxSeconds", "--samples N"),
        (["infer", "-i", "m.mln", "-q", "P", "-numChains", "2"], "-numChains", "--chains N"),
        (["learn", "m.mln", "-t", "a.db", "-dNumIter", "5"], "-dNumIter", "mlncla learn --help"),
        (["kb", "query", "x.kb", "-e", "a.db", "-lazy"], "-lazy", "grounds eagerly"),
    ],
)
def test_an_unsupported_alchemy_flag_is_an_error_naming_it(
    argv: list[str], flag: str, advice: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"does not take Alchemy's {flag}" in err
    assert "hint: " in err and advice in err
    assert "ignored explicit argument" not in err


def test_supported_alchemy_flags_and_attached_values_still_parse() -> None:
    parser = build_parser("infer")
    args = parser.parse_args(
        ["infer", "-i", "m.mln", "-e", "a.db", "-qSmokes", "-maxSteps", "50", "-ms"]
    )
    assert (args.query, args.samples, args.method) == (["Smokes"], 50, "mcsat")


def test_the_options_classes_defaults_are_read_not_copied() -> None:
    # rules_of reads the rules validate() was called with: the CLI's choices come from them.
    assert rules_of(InferenceOptions)["method"].describe().startswith("one of 'auto'")
    assert dataclasses.is_dataclass(LearnerConfig)
