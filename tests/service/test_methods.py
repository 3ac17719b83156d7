"""The service and its dashboard offer the inference methods the engine has: no more, no
fewer (the lists are written out so that the service's process need not import the
engine)."""

from __future__ import annotations

import typing

from mlncla.inference.engine import METHODS
from mlncla.service.dashboard.routes import _METHODS
from mlncla.service.schemas import QueryRequest


def test_the_query_schema_and_the_dashboard_offer_every_method() -> None:
    annotation = QueryRequest.model_fields["method"].annotation
    assert set(typing.get_args(annotation)) == set(METHODS)
    assert set(_METHODS) == set(METHODS)
