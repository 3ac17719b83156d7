"""The service's request and response bodies (pydantic v2 models; OpenAPI at ``/docs``)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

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

Evidence = str | list[str]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")  # a misspelt field is an error, not ignored


class LearnRequest(_Request):
    """One learning step: evidence, formulas, or both."""

    evidence: Evidence | None = Field(
        None,
        description="Alchemy .db text, or a list of ground atoms (item i is line i+1)",
        examples=[["IsA(Mug, Container)", "HasAffordance(Mug, Grasp)"]],
    )
    evidence_name: str = Field("evidence.db", description="file name shown in error positions")
    formulas: str | None = Field(None, description="Alchemy .mln text: declarations, formulas")
    formulas_name: str = Field("formulas.mln", description="file name shown in error positions")
    base: int | None = Field(
        None,
        ge=0,
        description="compute on this step and fail with 409 if it is no longer the last "
        "(default: the last step, recomputed if another writer gets there first)",
    )


class QueryRequest(_Request):
    """Marginals of the query predicates given evidence."""

    evidence: Evidence = Field(
        description="Alchemy .db text, or a list of ground atoms (item i is line i+1)"
    )
    evidence_name: str = Field("evidence.db", description="file name shown in error positions")
    query: list[str] | None = Field(None, description="query predicates (default: the KB's)")
    explain: list[str] = Field(default_factory=list, description="atoms to explain")
    method: Literal["auto", "exact", "mcsat", "gibbs", "map"] = "auto"
    seed: int | None = Field(None, description="for the sampling methods")
    closed_world: list[str] | None = Field(
        None, description="evidence predicates whose unlisted atoms are false"
    )
    open_world: list[str] | None = Field(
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
    to: int = Field(ge=0, description="restore the state after this step")
    base: int | None = Field(None, ge=0, description="fail with 409 unless this is the last step")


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
