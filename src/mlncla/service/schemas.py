"""The service's request and response bodies (pydantic v2 models; OpenAPI at ``/docs``)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

__all__ = [
    "CategoryInfo",
    "ErrorBody",
    "ExplanationBody",
    "Health",
    "HistoryPage",
    "KnowledgeSummary",
    "LearnRequest",
    "QueryRequest",
    "QueryResponse",
    "StepEntry",
    "TripletBody",
    "TripletPage",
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
    method: Literal["auto", "exact", "mcsat", "gibbs", "map"] = "auto"
    seed: int | None = Field(None, ge=0, le=MAX_SEED, description="for the sampling methods")
    timeout: Timeout = None
    closed_world: list[Name] | None = Field(
        None, description="evidence predicates whose unlisted atoms are false"
    )
    open_world: list[Name] | None = Field(
        None, description="evidence predicates whose unlisted atoms are unknown (summed over)"
    )


class ExplanationTerm(BaseModel):
    text: str
    weight: float
    contribution: float
    hard: bool


class ExplanationBody(BaseModel):
    atom: str
    probability: float
    log_odds: float
    exact: bool
    terms: list[ExplanationTerm]
    text: str


class QueryResponse(BaseModel):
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


class UndoRequest(_Request):
    to: Step = Field(description="restore the state after this step")
    base: Step | None = Field(None, description="fail with 409 unless this is the last step")


class UndoResponse(BaseModel):
    step: int
    to: int


class StepEntry(BaseModel):
    number: int
    created: str
    kind: str
    base: int | None
    inputs: dict[str, str]
    report: dict[str, Any]


class HistoryPage(BaseModel):
    last: int
    steps: list[StepEntry]


class CategoryInfo(BaseModel):
    index: int
    domains: list[str]
    templates: list[str]
    triplets: int


class KnowledgeSummary(BaseModel):
    step: int
    strategy: str
    predicates: list[str]
    domains: dict[str, list[str]]
    categories: list[CategoryInfo]


class TripletBody(BaseModel):
    formula: str
    weight: float
    count: float


class TripletPage(BaseModel):
    step: int
    category: int
    total: int
    offset: int
    triplets: list[TripletBody]


class Health(BaseModel):
    status: Literal["ok"]
    version: str
    knowledge_base: str
    step: int


class ErrorBody(BaseModel):
    error: str = Field(description="the error class, e.g. UndeclaredPredicateError")
    message: str
    hint: str | None
    file: str | None
    line: int | None
    column: int | None
    excerpt: str | None = Field(description="the offending line with a caret under it")
    text: str = Field(description="the whole message, exactly as the CLI prints it")
