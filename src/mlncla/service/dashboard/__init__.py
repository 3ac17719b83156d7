"""The dashboard of ``mlncla serve``: HTML pages at ``/`` to see what a knowledge base
holds and how it got there.

- ``/``: the summary (last step, strategy, predicates, domains, categories);
- ``/dashboard/timeline``: every step, what it brought (new predicates, domains,
  constants, formulas) and what it changed (categories trained, created, merged; what the
  strategy kept), with undo marks;
- ``/dashboard/formulas``: every formula with its category, weight and evidence count,
  sorted by any column and filtered by text and category;
- ``/dashboard/trajectory``: a plot of chosen formulas' weights over the steps;
- ``/dashboard/query``: evidence in, marginals out as bars, and the explanation of a
  chosen atom.

Pages are rendered on the server (jinja2 templates, SVG plots, no script and nothing
loaded from elsewhere); their data is computed by the service's worker processes, like
the API's queries. The Host and token rules are the API's: with a token, a browser logs
in once on ``/dashboard/login`` and keeps the token in a cookie of that site only
(``HttpOnly``, ``SameSite=Strict``), or sends ``Authorization: Bearer``.
"""

from mlncla.service.dashboard.routes import PAGES, Dashboard

__all__ = ["PAGES", "Dashboard"]
