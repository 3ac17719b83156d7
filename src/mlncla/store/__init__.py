"""Store layer: the persistent knowledge base (SQLite, one transaction per step)."""

from mlncla.store.knowledge_base import (
    SCHEMA_VERSION,
    HistoryEntry,
    KnowledgeBase,
    KnowledgeBaseError,
    digest,
)
from mlncla.store.serialize import knowledge_from_json, knowledge_to_json

__all__ = [
    "SCHEMA_VERSION",
    "HistoryEntry",
    "KnowledgeBase",
    "KnowledgeBaseError",
    "digest",
    "knowledge_from_json",
    "knowledge_to_json",
]
