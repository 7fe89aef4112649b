"""/docs and /redoc load only files the server itself serves (no CDN: spinweb runs offline)."""

from __future__ import annotations

import re

import pytest


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_docs_pages_use_local_assets(client, page):
    r = client.get(page)
    assert r.status_code == 200
    urls = re.findall(r"""(?:src|href)\s*=\s*["']([^"']+)["']""", r.text)
    urls += re.findall(r"""url:\s*['"]([^'"]+)['"]""", r.text)
    assert urls, "the page references no script"
    for url in urls:
        assert not re.match(r"(https?:)?//", url), f"{page} loads {url} from outside"
        if url.startswith("/docs-assets/"):
            assert client.get(url).status_code == 200, url
    assert "swagger-ui-bundle.js" in r.text or "redoc.standalone.js" in r.text
