"""Sphinx configuration of the quadadrc documentation (``make docs``; tools/build_docs.py).

``make docs`` stages the sources in ``build/docs/src`` and builds with this folder as the
configuration (``sphinx-build -c docs``), so what the build generates stays out of ``docs/``;
``sphinx-build docs DIR`` works as well (the generated folders, ``docs/generated`` and
``docs/auto_examples``, are ignored by git). The site is offline: Sphinx's own theme
(alabaster), MathJax served from ``_static`` (tools/build_docs.py fetches and checks it), and
``tools/check_offline.py`` finds no remote asset in the result.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from sphinx.ext import autosummary

import quadadrc

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tools"))
import build_docs  # noqa: E402  (tools/ is not a package)

project = "quadadrc"
author = "the quadadrc authors"
copyright = "2026, the quadadrc authors (MIT licence)"
version = release = quadadrc.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
# absolute: autosummary looks for templates relative to the (staged) source folder
templates_path = [str(HERE / "_templates")]
# For `sphinx-build docs DIR` (the staged tree has none of these).
exclude_patterns = ["_build", "_templates", "_static", "**.ipynb_checkpoints"]

# -- Markdown (the docs/*.md pages) -------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath"]

# -- API reference -----------------------------------------------------------------------------
autosummary_generate = True
autosummary_ignore_module_all = False      # a module's tables list its __all__
# The tables' one-line summaries end at the first full stop that is not an abbreviation's:
# the docstrings cite the paper ("(Eq. 46)", "Appl. Sci.").
_abbreviations = ("Eq.", "Eqs.", "Fig.", "Figs.", "Ref.", "ref.", "refs.", "Appl.", "Sci.")
autosummary.WELL_KNOWN_ABBREVIATIONS = tuple(  # type: ignore[attr-defined]
    dict.fromkeys(getattr(autosummary, "WELL_KNOWN_ABBREVIATIONS", ()) + _abbreviations))
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
# numpydoc: the members are documented by autodoc, not listed again (listing them in a
# toctree as well would document them twice)
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

# -- Gallery (examples/) -------------------------------------------------------------------------
sphinx_gallery_conf = {
    # ../examples, as an absolute path: the sources are staged elsewhere (build/docs/src)
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",             # generated in the (staged) source tree
    "filename_pattern": r"\.py$",                # run every example
    "ignore_pattern": r"__init__\.py",
    "abort_on_example_error": True,
    "image_scrapers": ("matplotlib",),
    # sys.argv is [script] while an example runs (the default reset_argv): its argparse sees
    # no arguments and writes into a temporary folder
    "remove_config_comments": True,
    "download_all_examples": True,
    "show_memory": False,
    # its pages of execution times load jQuery and DataTables from CDNs: not offline
    "write_computation_times": False,
    # the reading order (tools/build_docs.py GALLERY_ORDER), by name: a function here could
    # not be pickled with the environment
    "within_subsection_order": "build_docs.gallery_order",
}

# -- HTML ----------------------------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"quadadrc {release}"
html_theme_options = {
    "description": "ADRC controllers of a variable-mass quadrotor, in CasADi",
    "page_width": "1120px",
    "sidebar_width": "240px",
    "fixed_sidebar": False,
    "show_relbars": True,
    # no GitHub buttons or badges: they load images from remote hosts
    "github_button": False,
    "github_banner": False,
    "show_powered_by": True,
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}
# _static/custom.css is linked by alabaster itself. MathJax is served from the site
# (es5/tex-svg-full.js: TeX to SVG in one file, no web fonts; tools/build_docs.py)
html_static_path = ["_static", str(build_docs.ensure_mathjax())]
mathjax_path = build_docs.MATHJAX_PATH


# -- Docstrings: plain-text bars ---------------------------------------------------------------
# The library's docstrings are written for help() as much as for this site, and write norms
# and absolute values as |x|, which reStructuredText reads as a substitution reference (an
# error under -W). Every bar of the prose is escaped (it renders as a bar); code, literal
# and math blocks, doctests, inline literals and roles, and tables are left as they are.
_VERBATIM_DIRECTIVE = re.compile(r"^\s*\.\.\s+(code|code-block|sourcecode|math|raw|doctest|"
                                 r"testcode|testoutput|literalinclude|highlight)::")
_DIRECTIVE = re.compile(r"^\s*\.\.\s+[\w:-]+::")
_BACKTICKS = re.compile(r"``.*?``|`[^`]*`", re.S)


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _escape_paragraph(text: str) -> str:
    parts, end = [], 0
    for m in _BACKTICKS.finditer(text):
        parts.append(re.sub(r"(?<!\\)\|", r"\\|", text[end:m.start()]))
        parts.append(m.group(0))
        end = m.end()
    parts.append(re.sub(r"(?<!\\)\|", r"\\|", text[end:]))
    return "".join(parts)


def escape_bars(lines: list[str]) -> list[str]:
    """``lines`` (a docstring as reStructuredText) with the prose's ``|`` escaped."""
    out: list[str] = []
    para: list[str] = []
    verbatim_indent: int | None = None     # inside a literal block deeper than this indent
    doctest = False

    def flush() -> None:
        if para:
            out.extend(_escape_paragraph("\n".join(para)).split("\n"))
            para.clear()

    for line in lines:
        stripped = line.strip()
        if verbatim_indent is not None:
            if not stripped or _indent(line) > verbatim_indent:
                out.append(line)
                continue
            verbatim_indent = None
        if doctest:
            if stripped:
                out.append(line)
                continue
            doctest = False
        if not stripped:
            flush()
            out.append(line)
        elif stripped.startswith(">>>"):
            flush()
            doctest = True
            out.append(line)
        elif _VERBATIM_DIRECTIVE.match(line):
            flush()
            verbatim_indent = _indent(line)
            out.append(line)
        elif stripped.startswith(("| ", "+-", "+=")) or stripped == "|":
            flush()
            out.append(line)                 # a line block or a grid table
        elif stripped.endswith("::") and not _DIRECTIVE.match(line):
            para.append(line)
            flush()
            verbatim_indent = _indent(line)  # the indented literal block that follows
        else:
            para.append(line)
    flush()
    return out


def _process_docstring(app, what, name, obj, options, lines):
    lines[:] = escape_bars(lines)


def _signature(app, what, name, obj, options, signature, return_annotation):
    """A dataclass field's ``default_factory`` shows as ``<factory>``, which is no Python and
    leaves the whole signature unparsed (plain text, ``~`` marks and all): ``...`` instead."""
    if signature and "<factory>" in signature:
        return signature.replace("<factory>", "..."), return_annotation
    return None


def _skip_reexport(app, what, name, obj, skip, options):
    """A module's page documents what the module defines: a name its ``__all__`` re-exports
    from another module (``quadadrc.analysis.linear.trim`` is ``quadadrc.sim.trim.trim``) is
    documented there, once (twice would be a duplicate description)."""
    if what != "module" or skip:
        return None
    here = getattr(getattr(app.env, "current_document", None), "autodoc_module", "")
    home = getattr(obj, "__module__", None)
    if here and isinstance(home, str) and (callable(obj) or isinstance(obj, type)) \
            and home != here:
        return True
    return None


def setup(app):
    # after numpydoc (priority 500), on the reStructuredText it produced
    app.connect("autodoc-process-docstring", _process_docstring, priority=600)
    app.connect("autodoc-skip-member", _skip_reexport)
    app.connect("autodoc-process-signature", _signature)
