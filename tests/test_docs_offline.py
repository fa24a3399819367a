"""The documentation site loads nothing from the network (issue 24): tools/check_offline.py,
which `make docs` runs over out/docs, finds remote scripts, stylesheets, fonts, images and
frames, and lets ordinary hyperlinks be. On small strings (fast: no docs build here), and on
the built site when there is one."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "out" / "docs"


def _load():
    spec = importlib.util.spec_from_file_location("check_offline",
                                                  ROOT / "tools" / "check_offline.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("check_offline", module)
    spec.loader.exec_module(module)
    return module


co = _load()


def urls(text, kind):
    return [f.url for f in co.check_text(text, kind)]


def test_remote_script_found():
    html = ('<html><head>\n<script src="https://cdn.example.org/mathjax/tex-svg.js"></script>\n'
            '<script src="_static/doctools.js"></script></head></html>')
    found = co.check_text(html, "html")
    assert [(f.kind, f.url, f.line) for f in found] == \
        [("<script src>", "https://cdn.example.org/mathjax/tex-svg.js", 2)]


def test_remote_stylesheet_font_and_icon_found():
    html = ('<link rel="stylesheet" href="//fonts.example.com/css?family=Roboto">'
            '<link rel="preload" as="font" href="https://x.example/f.woff2">'
            '<link rel="icon" href="http://x.example/favicon.ico">'
            '<link rel="stylesheet" href="_static/alabaster.css">')
    assert urls(html, "html") == ["//fonts.example.com/css?family=Roboto",
                                  "https://x.example/f.woff2", "http://x.example/favicon.ico"]


def test_remote_image_frame_and_source_found():
    html = ('<img src="https://x.example/badge.svg"><img src="data:image/png;base64,AAAA">'
            '<iframe src="https://x.example/button.html"></iframe>'
            '<video><source src="//x.example/v.mp4"></video>'
            '<img srcset="a.png 1x, https://x.example/b.png 2x">')
    assert urls(html, "html") == ["https://x.example/badge.svg", "https://x.example/button.html",
                                  "//x.example/v.mp4", "https://x.example/b.png"]


def test_css_url_and_import_found():
    css = ('@import url("https://fonts.example.com/css2?family=Lato");\n'
           '@import "//x.example/more.css";\n'
           'body { background: url( http://x.example/bg.png ) }\n'
           'a { background: url("../img/local.png") } b { background: url(data:image/gif;x) }')
    found = co.check_text(css, "css")
    assert sorted((f.line, f.url) for f in found) == [
        (1, "https://fonts.example.com/css2?family=Lato"), (2, "//x.example/more.css"),
        (3, "http://x.example/bg.png")]


def test_css_inside_html_found():
    html = ('<style>body { font: url(https://x.example/f.woff) }</style>'
            '<div style="background-image: url(\'//x.example/a.png\')"></div>')
    assert urls(html, "html") == ["https://x.example/f.woff", "//x.example/a.png"]


def test_script_loading_remote_code_found():
    js = ('var s = document.createElement("script"); s.src = "https://cdn.example/x.js";\n'
          'el.innerHTML = \'<img src="https://x.example/i.png">\';\n'
          'import("https://esm.example/m.js"); fetch("//api.example/data.json");')
    assert urls(js, "js") == ["https://cdn.example/x.js", "https://x.example/i.png",
                              "https://esm.example/m.js", "//api.example/data.json"]
    inline = '<script>var s = {}; s.src = "https://cdn.example/x.js";</script>'
    assert urls(inline, "html") == ["https://cdn.example/x.js"]


def test_plain_hyperlinks_are_not_flagged():
    html = ('<p>See <a href="https://www.sphinx-doc.org/">Sphinx</a> and '
            '<a href="//example.org/x">x</a>; https://example.org in text.</p>'
            '<link rel="canonical" href="https://example.org/docs/">'
            '<script src="_static/searchtools.js"></script>')
    assert co.check_text(html, "html") == []
    # a link written by a script, a namespace, a URL in a comment: not assets either
    js = ('var a = \'<a href="https://www.mathjax.org">MathJax</a>\';\n'
          'var ns = "http://www.w3.org/2000/svg"; // https://example.org/notes')
    assert co.check_text(js, "js") == []


def test_site_walk_and_command_line(tmp_path, capsys):
    (tmp_path / "_static").mkdir()
    (tmp_path / "index.html").write_text('<a href="https://example.org">ok</a>'
                                         '<script src="_static/a.js"></script>')
    (tmp_path / "_static" / "a.js").write_text("var x = 1;")
    (tmp_path / "_static" / "s.css").write_text("p { color: red }")
    assert co.check_site(tmp_path) == []
    assert co.main([str(tmp_path)]) == 0
    (tmp_path / "_static" / "s.css").write_text("@import 'https://x.example/a.css';")
    found = co.check_site(tmp_path)
    assert [(Path(f.path).name, f.url) for f in found] == [("s.css", "https://x.example/a.css")]
    capsys.readouterr()
    assert co.main([str(tmp_path)]) == 1
    assert "s.css:1: css @import: https://x.example/a.css" in capsys.readouterr().out
    assert co.main([str(tmp_path / "missing")]) == 2


@pytest.mark.skipif(not (SITE / "index.html").is_file(), reason="no built site (make docs)")
def test_the_built_site_is_offline():
    found = co.check_site(SITE)
    assert not found, co.format_findings(found)
    assert (SITE / "_static" / "mathjax" / "tex-svg-full.js").is_file()
