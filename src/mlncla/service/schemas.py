"""The service's request and response bodies (pydantic v2 models; OpenAPI at ``/docs``)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

__all__ = [
    "CategoryInfo",
    "Convergence",
    "ErrorBody",
    "ExplanationBody",
    "FormulaChangeBody",
    "Health",
    "HistoryPage",
    "InitReport",
    "KnowledgeSummary",
    "LearnRequest",
    "QueryRequest",
    "QueryResponse",
    "StepElements",
    "StepEntry",
    "StepResponse",
    "TripletBody",
    "TripletPage",
    "UndoReport",
    "UndoRequest",
    "UndoResponse",
]

MAX_INTEGER = 2**63 - 1  # SQLite's largest integer: step numbers are stored as such
MAX_SEED = 2**64 - 1


def _text(value: str) -> str:
    # Half of a UTF-16 pair, sent as a JSON escape, is no text: no answer could hold it.
    if any("\ud800" <= c <= "\udfff" for c in value):
        raise ValueError(
            f"{value.encode('utf-8', 'backslashreplace').decode()!r} holds a lone "
            "surrogate, which is not text"
        )
    return value


Name = Annotated[str, AfterValidator(_text)]
# Long texts (evidence, formulas) are checked where they are read, with line and column.
Evidence = str | list[str]
Step = Annotated[int, Field(ge=0, le=MAX_INTEGER)]
Timeout = Annotated[
    float | None,
    Field(
        gt=0,
        description="seconds this request may take, waiting for a worker included "
        "(default: the server's; at most the server's maximum)",
    ),
]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")  # a misspelt field is an error, not ignored


class LearnRequest(_Request):
    """One learning step: evidence, formulas, or both."""

    evidence: Evidence | None = Field(
        None,
        description="Alchemy .db text, or a list of ground atoms (item i is line i+1)",
        examples=[["IsA(Mug, Container)", "HasAffordance(Mug, Grasp)"]],
    )
    evidence_name: Name = Field("evidence.db", description="file name shown in error positions")
    formulas: str | None = Field(None, description="Alchemy .mln text: declarations, formulas")
    formulas_name: Name = Field("formulas.mln", description="file name shown in error positions")
    base: Step | None = Field(
        None,
        description="compute on this step and fail with 409 if it is no longer the last "
        "(default: the last step, recomputed if another writer gets there first)",
    )
    timeout: Timeout = None


class QueryRequest(_Request):
    """Marginals of the query predicates given evidence."""

    evidence: Evidence = Field(
        description="Alchemy .db text, or a list of ground atoms (item i is line i+1)"
    )
    evidence_name: Name = Field("evidence.db", description="file name shown in error positions")
    query: list[Name] | None = Field(None, description="query predicates (default: the KB's)")
    explain: list[Name] = Field(default_factory=list, description="atoms to explain")
    method: Literal["auto", "exact", "mcsat", "gibbs", "tempering", "map"] = "auto"
    seed: int | None = Field(None, ge=0, le=MAX_SEED, description="for the sampling methods")
    timeout: Timeout = None
    closed_world: list[Name] | None = Field(
        None, description="evidence predicates whose unlisted atoms are false"
    )
    open_world: list[Name] | None = Field(
        None, description="evidence predicates whose unlisted atoms are unknown (summed over)"
    )


class ExplanationTerm(BaseModel):
    """One ground formula that pulls the explained atom's log-odds: its text (``+`` constants filled
    in), its weight (formula weight times multiplicity), its contribution to the log-odds (> 0
    supports the atom, < 0 opposes it) and whether it is hard."""

    text: str
    weight: float
    contribution: float
    hard: bool


class ExplanationBody(BaseModel):
    """Why an atom got its probability: the probability and log-odds, whether they are exact, the
    ground formulas that pull it up or down (``terms``), and the same account as plain text
    (``text``, as the CLI prints it)."""

    atom: str
    probability: float
    log_odds: float
    exact: bool
    terms: list[ExplanationTerm]
    text: str


class Convergence(BaseModel):
    """How the marginals were computed, and how well sampled ones converged."""

    exact_components: int = Field(description="components solved exactly")
    sampled_components: int = Field(description="components solved by sampling")
    samples: int = Field(description="samples drawn over all chains (0: none sampled)")
    chains: int
    max_rhat: float | None = Field(
        description="the largest split-R-hat of a sampled marginal (None: nothing sampled); "
        "above 1.1 the chains disagree"
    )
    min_effective_samples: float | None = Field(
        description="the smallest effective sample size of a sampled marginal"
    )
    converged: bool = Field(description="every sampled marginal has split-R-hat <= 1.1")


class QueryResponse(BaseModel):
    """The answer of ``POST /query``: the marginal probability of every query atom, the explanations
    asked for, and how the marginals were computed."""

    step: int = Field(description="the knowledge base step that answered")
    method: str
    exact: bool = Field(description="every marginal was computed exactly")
    marginals: dict[str, float]
    explanations: list[ExplanationBody] = []
    wall_time: float = Field(description="seconds the server spent computing the answer")
    cached: bool = Field(
        default=False, description="answered from the per-step cache of deterministic answers"
    )
    warnings: list[str] = Field(
        default_factory=list,
        description="assumptions taken (e.g. objects without a property atom) and sampling "
        "problems",
    )
    convergence: Convergence | None = Field(
        default=None, description="exact and sampled components, R-hat, effective samples"
    )


class StepElements(BaseModel):
    """A step's predicates, domains, constants (per domain) and formulas."""

    predicates: list[str]
    domains: list[str]
    constants: dict[str, list[str]]
    formulas: list[str]


class FormulaChangeBody(BaseModel):
    """What the step did to one formula's triplet (w, z)."""

    formula: str
    category: int
    weight_before: float | None = Field(description="None: a new formula")
    count_before: float | None
    weight_trained: float | None = Field(description="None: not trained in this step")
    count_step: float | None
    weight_after: float
    count_after: float
    kept: str = Field(description="old, new, blend, added (a new formula) or untrained")


class StepResponse(BaseModel):
    """A learning step's report (:class:`mlncla.knowledge.StepReport`)."""

    step: int = Field(description="the number the step was stored as")
    base: int | None = Field(description="the step it was computed on")
    mode: Literal["weights", "structure", "none"]
    known: StepElements
    unknown: StepElements
    known_fraction: float
    categories_touched: list[int]
    categories_created: list[int]
    categories_merged: list[tuple[int, int]] = Field(description="(merged away, into)")
    methods: dict[str, str] = Field(description="per touched category: how it was trained")
    categories_untrained: list[int] = []
    clauses_added: list[str] = []
    clauses_retired: list[str] = Field(
        default_factory=list, description="OSL: clauses trained below its weight threshold"
    )
    declarations_changed: list[str] = []
    wall_time: float
    inputs: dict[str, str] = Field(default_factory=dict, description="name -> sha256")
    formulas_kept: dict[str, int] = Field(
        default_factory=dict, description="how many formulas the strategy kept in each way"
    )
    formulas: list[FormulaChangeBody] | None = Field(
        default=None, description="every formula's weights and counts (report=full only)"
    )


class UndoRequest(_Request):
    """Restore the knowledge base to its state after step ``to``; the restoration is stored as a new
    step."""

    to: Step = Field(description="restore the state after this step")
    base: Step | None = Field(None, description="fail with 409 unless this is the last step")


class UndoResponse(BaseModel):
    """The answer of ``POST /undo``: the new step's number and the step it restored."""

    step: int
    to: int


StepKind = Literal["init", "learn", "undo"]


class InitReport(BaseModel):
    """What an ``init`` step stored: how many formula templates the initial MLN had."""

    model_config = ConfigDict(extra="forbid")  # so that no other report reads as one

    templates: int | None = Field(default=None, description="None: not recorded")


class UndoReport(BaseModel):
    """What an ``undo`` step stored: the step whose state it restored."""

    model_config = ConfigDict(extra="forbid")

    to: int


class StepEntry(BaseModel):
    """One stored step: its number, creation time (ISO 8601, UTC), kind (``init``,
    ``learn`` or ``undo``), the step it was computed on, the SHA-256 of its inputs by name,
    and its report: a learning step's as ``POST /steps`` answered it (summarised unless
    ``report=full``), an undo's restored step, an init's number of templates."""

    number: int
    created: str
    kind: StepKind
    base: int | None
    inputs: dict[str, str]
    report: StepResponse | UndoReport | InitReport


class HistoryPage(BaseModel):
    """The answer of ``GET /history``: the last step's number and one page of steps."""

    last: int
    steps: list[StepEntry]


class CategoryInfo(BaseModel):
    """One knowledge category: its index, the domains its formulas range over, its formula templates
    (hard ones end with ``.``) and how many triplets it holds."""

    index: int
    domains: list[str]
    templates: list[str]
    triplets: int


class KnowledgeSummary(BaseModel):
    """The answer of ``GET /knowledge``: the step described, the updating strategy, the predicate
    declarations, every domain's constants, and the knowledge categories."""

    step: int
    strategy: str
    predicates: list[str]
    domains: dict[str, list[str]]
    categories: list[CategoryInfo]


class TripletBody(BaseModel):
    """One formula of a category with its weight w and evidence count z."""

    formula: str
    weight: float
    count: float


class TripletPage(BaseModel):
    """The answer of ``GET /knowledge/categories/{index}/triplets``: one page of the category's
    triplets, starting at ``offset``, out of ``total``."""

    step: int
    category: int
    total: int
    offset: int
    triplets: list[TripletBody]


class Health(BaseModel):
    """The answer of ``GET /health``: the server is up, its version, the knowledge base file it
    serves and that file's last step."""

    status: Literal["ok"]
    version: str
    knowledge_base: str
    step: int


class ErrorBody(BaseModel):
    """The body of every error answer of the API (4xx and 5xx): the error class, the message,
    the hint on how to fix it, and the position in the request's text (file, line, column,
    excerpt) when the error is in a sent file."""

    error: str = Field(description="the error class, e.g. UndeclaredPredicateError")
    message: str
    hint: str | None
    file: str | None
    line: int | None
    column: int | None
    excerpt: str | None = Field(description="the offending line with a caret under it")
    text: str = Field(description="the whole message, exactly as the CLI prints it")
