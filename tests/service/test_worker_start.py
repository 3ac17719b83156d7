"""A worker's start: what its imports and the opened store made is frozen for the collector."""

from __future__ import annotations

import gc
import multiprocessing
import signal
import threading
from pathlib import Path

from mlncla.service import worker
from mlncla.store import StoreOptions


def test_a_worker_freezes_what_its_start_made_and_not_the_knowledge(kb_file: Path) -> None:
    # worker.run in this process's main thread (it sets a signal handler), the parent's
    # end read by a thread that closes it once the worker is ready: the worker then returns
    parent, child = multiprocessing.Pipe()
    replies: list[object] = []

    def parent_side() -> None:
        replies.append(parent.recv())
        replies.append(gc.get_freeze_count())
        # frozen objects are not listed: the knowledge read for the first query is
        replies.append(any(type(o).__name__ == "KnowledgeList" for o in gc.get_objects()))
        parent.close()

    handler = signal.getsignal(signal.SIGINT)
    gc.unfreeze()
    reader = threading.Thread(target=parent_side)
    reader.start()
    try:
        worker.run(child, kb_file, StoreOptions())
        reader.join(10)
    finally:
        signal.signal(signal.SIGINT, handler)
        gc.unfreeze()
    ready, frozen, knowledge_collectable = replies
    assert ready == ("ready", None)
    assert isinstance(frozen, int) and frozen > 10_000
    assert knowledge_collectable
