"""The dashboard in a real browser: headless Chromium (Debian's ``chromium`` and
``chromium-driver``, which ``make test`` installs when run as root) driven by selenium.
One browser for the module; each test leaves a screenshot in the module's output folder."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from mlncla.service import ServerThread
from tests.service.dashboard.conftest import STEPS, TOKEN

webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support import expected_conditions  # noqa: E402
from selenium.webdriver.support.select import Select  # noqa: E402
from selenium.webdriver.support.wait import WebDriverWait  # noqa: E402

_BROWSERS = ("chromium", "chromium-browser", "google-chrome")
_INSTALL = (
    "headless Chromium is not installed: run 'make test' as root (it installs Debian's "
    "chromium and chromium-driver), or 'apt-get install chromium chromium-driver'"
)

# A renderer starved of CPU by a parallel test run can miss chromedriver's deadlines: the
# browser tests run with the load-sensitive ones, alone.
pytestmark = pytest.mark.timing

EVIDENCE = "IsA(Cup, Container)\nHasSize(Cup, D1)\nHasWeight(Cup, W1)"
ATOM = "HasAffordance(Cup,Grasp)"


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("screenshots")


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    binary = next((found for name in _BROWSERS if (found := shutil.which(name))), None)
    driver_path = shutil.which("chromedriver")
    if binary is None or driver_path is None:
        pytest.skip(_INSTALL)
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(argument)
    options.add_argument("--window-size=1280,1000")
    # Given both paths, selenium looks nothing up on the network.
    driver = webdriver.Chrome(options=options, service=webdriver.ChromeService(driver_path))
    driver.set_page_load_timeout(60)
    driver.implicitly_wait(10)  # for the elements of a page still loading
    try:
        yield driver
    finally:
        driver.quit()


def _click(browser: Any, element_id: str) -> None:
    """Click a link or a submit button and wait for the next page."""
    page = browser.find_element(By.TAG_NAME, "html")
    browser.find_element(By.ID, element_id).click()
    WebDriverWait(browser, 60).until(expected_conditions.staleness_of(page))


def _shot(browser: Any, folder: Path, name: str) -> None:
    path = folder / f"{name}.png"
    assert browser.save_screenshot(str(path))
    assert path.stat().st_size > 1000


def test_summary_and_timeline(browser: Any, server: ServerThread, screenshots: Path) -> None:
    browser.get(server.url + "/")
    assert browser.find_element(By.ID, "last-step").text == str(STEPS - 1)
    _shot(browser, screenshots, "summary")
    page = browser.find_element(By.TAG_NAME, "html")
    browser.find_element(By.LINK_TEXT, "timeline").click()
    WebDriverWait(browser, 60).until(expected_conditions.staleness_of(page))
    entries = browser.find_elements(By.CSS_SELECTOR, "#timeline > li")
    assert len(entries) == STEPS
    assert "undone by step 7" in entries[6].text
    assert "restores step 5" in entries[7].text
    _shot(browser, screenshots, "timeline")


def _cells(browser: Any, css: str, attribute: str = "") -> list[str]:
    """The texts (or an attribute) of the elements ``css``, in one round trip."""
    script = (
        "return [...document.querySelectorAll(arguments[0])]"
        ".map(e => arguments[1] ? e.getAttribute(arguments[1]) : e.textContent)"
    )
    values: list[str] = browser.execute_script(script, css, attribute)
    return values


def _weights(browser: Any) -> list[float]:
    return [float(v) for v in _cells(browser, "#formulas td.weight", "data-value")]


def test_formulas_sort_and_filter(browser: Any, server: ServerThread, screenshots: Path) -> None:
    browser.get(server.url + "/dashboard/formulas")
    _click(browser, "sort-weight")
    ascending = _weights(browser)
    assert len(ascending) == 100
    assert ascending == sorted(ascending)
    _click(browser, "sort-weight")  # again: descending
    descending = _weights(browser)
    assert descending == sorted(descending, reverse=True)
    assert descending[0] > ascending[0]
    box = browser.find_element(By.ID, "filter-text")
    box.clear()
    box.send_keys("Grasp")
    _click(browser, "filter-apply")
    texts = _cells(browser, "#formulas td.text")
    assert texts
    assert all("Grasp" in t for t in texts)
    assert _weights(browser) == sorted(_weights(browser), reverse=True)  # the sort is kept
    _shot(browser, screenshots, "formulas")


def test_weights_over_steps(browser: Any, server: ServerThread, screenshots: Path) -> None:
    browser.get(server.url + "/dashboard/formulas?text=Grasp&sort=weight&order=desc")
    texts = _cells(browser, "#formulas td.text")
    boxes = browser.find_elements(By.CSS_SELECTOR, "#formulas input[type=checkbox]")
    for box in boxes[:2]:
        box.click()
    _click(browser, "plot")
    assert len(browser.find_elements(By.CSS_SELECTOR, "#trajectory svg polyline")) >= 2
    legend = browser.find_elements(By.CSS_SELECTOR, "#legend tr")
    assert len(legend) == 3  # the header and the two formulas
    assert texts[0] in legend[1].text
    _shot(browser, screenshots, "trajectory")


def test_query_form(browser: Any, server: ServerThread, screenshots: Path) -> None:
    browser.get(server.url + "/dashboard/query")
    browser.find_element(By.ID, "evidence").send_keys(EVIDENCE)
    _click(browser, "run-query")
    rows = browser.find_elements(By.CSS_SELECTOR, "#marginals tr.marginal")
    assert rows
    shown = {r.get_attribute("data-atom"): r for r in rows}
    api = httpx.post(server.url + "/query", json={"evidence": EVIDENCE.splitlines()}, timeout=60)
    marginals = api.json()["marginals"]
    assert set(shown) == set(marginals)
    row = shown[ATOM]
    assert float(row.get_attribute("data-probability")) == marginals[ATOM]
    assert row.find_elements(By.TAG_NAME, "td")[1].text == f"{marginals[ATOM]:.6f}"
    assert browser.find_elements(By.CSS_SELECTOR, "#bars svg rect")
    # Explain one atom: chosen from the answer's atoms, the evidence kept in the form.
    Select(browser.find_element(By.ID, "explain")).select_by_visible_text(ATOM)
    _click(browser, "run-query")
    heading = browser.find_element(By.CSS_SELECTOR, "h3").text
    assert heading == f"Why {ATOM}: {marginals[ATOM]:.4f}"
    assert len(browser.find_elements(By.CSS_SELECTOR, "#explanation tr")) > 1
    _shot(browser, screenshots, "query")


def test_login(browser: Any, guarded: ServerThread, screenshots: Path) -> None:
    browser.get(guarded.url + "/dashboard/timeline")
    assert browser.current_url == guarded.url + "/dashboard/login"
    browser.find_element(By.ID, "token").send_keys("not-the-token-at-all")
    _click(browser, "login")
    assert "not the token" in browser.find_element(By.ID, "error").text
    _shot(browser, screenshots, "login")
    browser.find_element(By.ID, "token").send_keys(TOKEN)
    _click(browser, "login")
    assert browser.current_url == guarded.url + "/"
    assert browser.find_element(By.ID, "last-step").text == str(STEPS - 1)
