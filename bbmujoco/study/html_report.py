"""``report.html``: the study's Markdown report as a page that plays its videos in place.

The page is rendered from the very Markdown of ``report.md`` (markdown-it with GitHub's
tables), so the two hold the same text, tables and figures; a link to an MP4 becomes a
``<video>`` player. Every link stays relative, so the study folder opens from disk in a
browser, with no server.
"""

from __future__ import annotations

from html import escape

from markdown_it import MarkdownIt
from markdown_it.rules_core import StateCore
from markdown_it.token import Token

#: The page's look: readable on a light or a dark system theme.
STYLE = """
:root { color-scheme: light dark; }
body { font-family: system-ui, sans-serif; max-width: 1000px; margin: 2em auto;
       padding: 0 1em; line-height: 1.45; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #8888; padding: 0.25em 0.6em; text-align: left; }
th { background: #8882; }
img, video { max-width: 100%; height: auto; display: block; margin: 0.6em 0; }
code { font-size: 0.9em; }
"""


def _video_players(state: StateCore) -> None:
    """Replace each link to an ``.mp4`` (and its text) by a ``<video>`` player of it."""
    for token in state.tokens:
        if token.type != "inline" or not token.children:
            continue
        children: list[Token] = []
        skipping = False
        for child in token.children:
            href = str(child.attrGet("href") or "") if child.type == "link_open" else ""
            if href.endswith(".mp4"):
                player = Token("html_inline", "", 0)
                player.content = (
                    f'<video controls preload="metadata" src="{escape(href)}" '
                    f'title="{escape(href)}"></video>'
                )
                children.append(player)
                skipping = True
            elif skipping:
                skipping = child.type != "link_close"
            else:
                children.append(child)
        token.children = children


def to_html(markdown: str) -> str:
    """The report's Markdown as a whole HTML page, its title from the first heading."""
    md = MarkdownIt("commonmark").enable("table")
    md.core.ruler.push("video_players", _video_players)
    title = next((line[2:] for line in markdown.splitlines() if line.startswith("# ")), "report")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
        f"{md.render(markdown)}</body>\n</html>\n"
    )
