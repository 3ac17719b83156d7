"""The dashboard's pages over HTTP (no browser): content, errors, the token and Host rules."""

from __future__ import annotations

import re
from html import unescape
from pathlib import Path

import httpx
import pytest

from mlncla.service import ServerThread, ServiceOptions
from tests.service.dashboard.conftest import STEPS, TOKEN

EVIDENCE = "IsA(Cup, Container)\nHasSize(Cup, D1)\nHasWeight(Cup, W1)"
ATOM = "HasAffordance(Cup,Grasp)"


def _get(server: ServerThread, path: str, **kwargs: object) -> httpx.Response:
    return httpx.get(server.url + path, timeout=60, **kwargs)  # type: ignore[arg-type]


def test_summary_and_timeline(server: ServerThread) -> None:
    summary = _get(server, "/")
    assert summary.status_code == 200
    assert summary.headers["content-type"].startswith("text/html")
    assert re.search(r'id="last-step">7<', summary.text)
    assert "HasAffordance" in summary.text
    timeline = _get(server, "/dashboard/timeline").text
    assert timeline.count('class="step ') == STEPS
    # step 6 is taken back by step 7, which restores step 5
    assert re.search(r'data-step="6">.*?undone by step 7', timeline, re.S)
    assert re.search(r'data-step="7">.*?restores step 5', timeline, re.S)
    assert "5 new object constants" in timeline


def test_no_network_resource(server: ServerThread) -> None:
    """Every page stands alone: no script, no stylesheet or image from elsewhere."""
    for path in ("/", "/dashboard/timeline", "/dashboard/formulas", "/dashboard/query"):
        text = _get(server, path).text
        assert "<script" not in text
        assert not re.search(r'(src|href)="(https?:)?//', text), path


def _rows(text: str) -> list[tuple[str, float]]:
    found = re.findall(
        r'class="text"><code>(.*?)</code>.*?class="number weight" data-value="(.*?)"', text, re.S
    )
    return [(unescape(formula), float(weight)) for formula, weight in found]


def test_formulas_sort_and_filter(server: ServerThread) -> None:
    rows = _rows(_get(server, "/dashboard/formulas", params={"sort": "weight"}).text)
    assert len(rows) == 100  # one page
    weights = [w for _, w in rows]
    assert weights == sorted(weights)
    down = _rows(_get(server, "/dashboard/formulas?sort=weight&order=desc").text)
    assert [w for _, w in down] == sorted((w for _, w in down), reverse=True)
    assert down[0][1] > rows[0][1]
    chosen = _rows(_get(server, "/dashboard/formulas", params={"text": "lookthrough"}).text)
    assert chosen
    assert all("LookThrough" in f for f, _ in chosen)


def test_trajectory(server: ServerThread) -> None:
    formula = "IsA(o, Animal) => HasAffordance(o, Grasp)"
    page = _get(server, "/dashboard/trajectory", params={"formula": formula}).text
    assert "<svg" in page
    assert page.count("<polyline") == 1  # no gap: the formula exists at every step
    assert "undo to 5" in page  # the undo step is marked
    assert unescape(page).count(formula) >= 2  # legend and the form


def _marginal(text: str, atom: str) -> float:
    match = re.search(rf'data-atom="{re.escape(atom)}" data-probability="(.*?)"', text)
    assert match, atom
    return float(match.group(1))


def test_query_form_answers_as_the_api(server: ServerThread) -> None:
    page = httpx.post(
        server.url + "/dashboard/query",
        data={"evidence": EVIDENCE, "query": "", "method": "auto", "explain": ATOM},
        timeout=60,
    )
    assert page.status_code == 200
    api = httpx.post(
        server.url + "/query", json={"evidence": EVIDENCE.splitlines()}, timeout=60
    ).json()
    assert _marginal(page.text, ATOM) == api["marginals"][ATOM]
    assert f"Why {ATOM}" in page.text
    assert 'id="explanation"' in page.text


def test_query_form_shows_errors(server: ServerThread) -> None:
    page = httpx.post(
        server.url + "/dashboard/query", data={"evidence": "IsAA(Cup, Container)"}, timeout=60
    )
    assert page.status_code == 400
    assert "evidence.db:1:1: predicate &#39;IsAA&#39; is not declared" in page.text
    assert 'id="error"' in page.text
    bad = httpx.post(
        server.url + "/dashboard/query", data={"evidence": "IsA(Cup, Container)", "method": "x"}
    )
    assert bad.status_code == 422
    assert "the form is not valid" in bad.text


def test_token_by_login_form_and_cookie(guarded: ServerThread) -> None:
    with httpx.Client(base_url=guarded.url, timeout=60) as client:
        to_login = client.get("/")
        assert to_login.status_code == 303
        assert to_login.headers["location"] == "/dashboard/login"
        assert client.get("/dashboard/formulas").status_code == 303
        form = client.get("/dashboard/login")
        assert form.status_code == 200
        assert 'name="token"' in form.text
        wrong = client.post("/dashboard/login", data={"token": "not-the-token-at-all"})
        assert wrong.status_code == 401
        assert "not the token this service was started with" in wrong.text
        right = client.post("/dashboard/login", data={"token": TOKEN})
        assert right.status_code == 303
        cookie = right.headers["set-cookie"]
        assert "HttpOnly" in cookie
        assert "SameSite=strict" in cookie
        assert client.get("/").status_code == 200  # the cookie is sent from now on
        # The cookie opens pages only: the API still needs the header.
        assert client.get("/knowledge").status_code == 401


def test_token_by_header(guarded: ServerThread) -> None:
    page = _get(guarded, "/dashboard/timeline", headers={"Authorization": f"Bearer {TOKEN}"})
    assert page.status_code == 200
    wrong = _get(guarded, "/", cookies={"mlncla_token": "x" * 40})
    assert wrong.status_code == 303
    malformed = _get(guarded, "/", headers={"Cookie": 'mlncla_token="unterminated; a=\x7f'})
    assert malformed.status_code == 303


def test_host_rule(guarded: ServerThread) -> None:
    for path in ("/", "/dashboard/login"):
        refused = _get(guarded, path, headers={"Host": "evil.example"})
        assert refused.status_code == 400
        assert refused.json()["error"] == "HostNotAllowedError"


def test_no_login_without_token(server: ServerThread) -> None:
    assert _get(server, "/dashboard/login").status_code == 303


@pytest.mark.parametrize(
    ("path", "fragment"),
    [("/dashboard/formulas?sort=nope", "sort"), ("/dashboard/formulas?offset=-1", "offset")],
)
def test_bad_parameters(server: ServerThread, path: str, fragment: str) -> None:
    response = _get(server, path)
    assert response.status_code == 422
    assert fragment in response.json()["message"]


def test_errors_are_pages(server: ServerThread) -> None:
    missing = _get(server, "/dashboard/formulas?step=99")
    assert missing.status_code == 404
    assert missing.headers["content-type"].startswith("text/html")
    assert "no step 99 in" in missing.text


def test_a_page_past_its_time_limit(eight_steps: Path) -> None:
    options = ServiceOptions(workers=1, query_timeout=0.05)
    with ServerThread(eight_steps, options=options) as slow:
        page = _get(slow, "/dashboard/trajectory", params={"formula": "IsA(o, Animal)"})
        health = _get(slow, "/health")  # the worker was replaced: the server goes on
    assert page.status_code == 504
    assert page.headers["content-type"].startswith("text/html")
    assert "the dashboard page did not finish within its time limit of 0.05 s" in page.text
    assert "--query-timeout" in page.text
    assert health.status_code == 200


def test_formulas_of_step_zero(server: ServerThread) -> None:
    page = _get(server, "/dashboard/formulas", params={"step": 0, "text": "Grasp"}).text
    assert "step 0: " in page
    assert all(weight == 0.0 for _, weight in _rows(page))  # the model's weights
    link = re.search(r'href="([^"]*)" id="sort-weight"', page)
    assert link
    assert "step=0" in unescape(link.group(1))  # sorting stays on step 0
