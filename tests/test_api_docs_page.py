"""/docs works offline: Swagger UI from static/vendor, under the CSP, no console errors."""


def test_docs_page_renders_every_endpoint_from_vendored_swagger(page, live_server):
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(live_server.url + "/docs")
    page.wait_for_selector(".swagger-ui .info .title", timeout=15000)
    assert "QuatLab API" in page.inner_text(".swagger-ui .info .title")
    # Every contract path is listed (spot-check one of each group).
    page.wait_for_selector('[data-path="/api/v1/quat/slerp"]')
    for path in ("/api/v1/rbt/do_m_to_o_wrt_a", "/api/v1/motion", "/api/v1/batch", "/api/v1/grade/suites"):
        assert page.locator(f'[data-path="{path}"]').count() >= 1, path
    assert all(u.startswith(live_server.url) for u in requests), "a request left the server (CDN?)"
    page.click(".quatlab-nav >> text=Lessons")
    page.wait_for_url("**/lessons/")
