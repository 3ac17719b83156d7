"""Store layer: the persistent knowledge base (SQLite, one serialisable transaction per step)."""

from mlncla.store.connections import StoreHooks, StoreOptions
from mlncla.store.errors import (
    KnowledgeBaseBusyError,
    KnowledgeBaseDamagedError,
    KnowledgeBaseError,
    KnowledgeBaseFullError,
    KnowledgeBaseReadOnlyError,
    StepConflictError,
)
from mlncla.store.integrity import StepCheck, Verification, verify_file
from mlncla.store.knowledge_base import SCHEMA_VERSION, HistoryEntry, KnowledgeBase, digest
from mlncla.store.serialize import knowledge_from_json, knowledge_to_json

__all__ = [
    "SCHEMA_VERSION",
    "HistoryEntry",
    "KnowledgeBase",
    "KnowledgeBaseBusyError",
    "KnowledgeBaseDamagedError",
    "KnowledgeBaseError",
    "KnowledgeBaseFullError",
    "KnowledgeBaseReadOnlyError",
    "StepCheck",
    "StepConflictError",
    "StoreHooks",
    "StoreOptions",
    "Verification",
    "digest",
    "knowledge_from_json",
    "knowledge_to_json",
    "verify_file",
]
