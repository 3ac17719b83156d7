"""Service layer: the knowledge base over HTTP (``mlncla serve``; FastAPI + uvicorn).

Needs the ``service`` extra (``pip install 'mlncla[service]'``); nothing else in mlncla
imports this package.
"""

from mlncla.service.app import create_app
from mlncla.service.inputs import ServiceInputError
from mlncla.service.middleware import RequestTooLargeError
from mlncla.service.options import ServiceOptions
from mlncla.service.server import ServerThread, ServiceStartError, serve

__all__ = [
    "RequestTooLargeError",
    "ServerThread",
    "ServiceInputError",
    "ServiceOptions",
    "ServiceStartError",
    "create_app",
    "serve",
]
