"""The repository stands on its own: every link into docs/ resolves, nothing cites outside it."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCES = [
    *ROOT.glob("*.md"),
    *ROOT.glob("docs/*.md"),
    *(p for p in ROOT.glob("mjcf/*") if p.is_file()),  # not a __pycache__ of Python's
    *ROOT.glob("bbmujoco/**/*.py"),
    *ROOT.glob("controllers/**/*.py"),
    *ROOT.glob("tests/*.py"),
]
PATH = re.compile(r"`((?:bbmujoco|controllers|mjcf|tests|scripts)/[\w/.]+)`")
DOTTED = re.compile(r"`((?:bbmujoco|controllers)(?:\.\w+)+)`")
LINK = re.compile(r"docs/([\w-]+\.md)(?:#([\w-]+))?")


def _anchors(markdown: str) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    out = set()
    for line in markdown.splitlines():
        if line.startswith("#"):
            text = line.lstrip("#").strip().lower()
            out.add(re.sub(r"[^\w\- ]", "", text).replace(" ", "-"))
    return out


def test_every_docs_reference_resolves():
    seen = 0
    for source in SOURCES:
        text = source.read_text(errors="replace")
        for name, anchor in LINK.findall(text):
            target = ROOT / "docs" / name
            assert target.is_file(), f"{source.name}: docs/{name}"
            if anchor:
                assert anchor in _anchors(target.read_text()), f"{source.name}: {name}#{anchor}"
            seen += 1
    assert seen >= 8


def test_nothing_points_outside_the_repository():
    for source in SOURCES:
        if source.name == "test_docs.py":
            continue
        text = source.read_text(errors="replace")
        for outside in ("SPEC.md", "SPEC §", "SPEC 4", "MUJOCO-NOTES", "DESIGN.md", "shared/"):
            assert outside not in text, f"{source.relative_to(ROOT)} cites {outside}"


def _link_targets(markdown: str) -> set[str]:
    """The targets of a Markdown page's links, as a GFM renderer reads them."""
    from markdown_it import MarkdownIt

    tokens = MarkdownIt("commonmark").enable("table").parse(markdown)
    inline = [child for token in tokens for child in token.children or ()]
    return {token.attrs["href"] for token in inline if token.type == "link_open"}


def test_the_docs_index_links_every_page():
    """docs/README.md links each page of docs/ (a name in prose, or a dead link, is not one)."""
    index = (ROOT / "docs" / "README.md").read_text()
    targets = {target.partition("#")[0] for target in _link_targets(index)}
    pages = {page.name for page in (ROOT / "docs").glob("*.md")} - {"README.md"}
    assert pages and pages <= targets
    # every link into docs/ from the index leads to a page there
    assert {t for t in targets if not t.startswith("../")} <= pages


def test_a_page_named_but_not_linked_is_not_listed():
    assert _link_targets("- machine.md: the machine\n- [model](model.md#trim)\n") == {
        "model.md#trim"
    }


def test_every_module_the_docs_name_imports():
    import importlib

    named = 0
    for page in [ROOT / "README.md", *ROOT.glob("docs/*.md"), ROOT / "mjcf" / "README.md"]:
        for dotted in DOTTED.findall(page.read_text()):
            parts = dotted.split(".")
            for cut in range(len(parts), 0, -1):  # the longest importable prefix, then attributes
                try:
                    target = importlib.import_module(".".join(parts[:cut]))
                    break
                except ImportError:
                    continue
            for attribute in parts[cut:]:
                assert hasattr(target, attribute), f"{page.name} names {dotted}"
                target = getattr(target, attribute)
            named += 1
    assert named >= 3


def test_every_path_the_docs_name_exists():
    named = 0
    for page in [ROOT / "README.md", *ROOT.glob("docs/*.md"), ROOT / "mjcf" / "README.md"]:
        for path in PATH.findall(page.read_text()):
            assert (ROOT / path.rstrip("/")).exists(), f"{page.name} names {path}"
            named += 1
    assert named >= 20
