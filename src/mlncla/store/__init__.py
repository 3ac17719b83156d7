"""Store layer: the persistent knowledge base (SQLite, one serialisable transaction per step)."""

from mlncla.store.connections import StoreHooks, StoreOptions
from mlncla.store.errors import (
    KnowledgeBaseBusyError,
    KnowledgeBaseError,
    KnowledgeBaseFullError,
    KnowledgeBaseReadOnlyError,
    StepConflictError,
)
from mlncla.store.knowledge_base import SCHEMA_VERSION, HistoryEntry, KnowledgeBase, digest
from mlncla.store.serialize import knowledge_from_json, knowledge_to_json

__all__ = [
    "SCHEMA_VERSION",
    "HistoryEntry",
    "KnowledgeBase",
    "KnowledgeBaseBusyError",
    "KnowledgeBaseError",
    "KnowledgeBaseFullError",
    "KnowledgeBaseReadOnlyError",
    "StepConflictError",
    "StoreHooks",
    "StoreOptions",
    "digest",
    "knowledge_from_json",
    "knowledge_to_json",
]
