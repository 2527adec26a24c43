"""The docs speak of the project as it is: a README of at most 12 KB whose links resolve, and
no development history (session or issue numbers, placeholders) in the product."""
from __future__ import annotations

import re
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[1]
PRODUCT = ('aibo_gait_ros', 'test', 'docs', 'launch', 'config', 'bags')


def test_readme_is_at_most_12_kb_and_its_links_resolve():
    """README.md ≤ 12 KB (details live in docs/), and every relative link points at a file."""
    readme = SOURCE / 'README.md'
    assert readme.stat().st_size <= 12 * 1024
    links = re.findall(r'\]\(([^)#\s]+)\)', readme.read_text())
    assert links
    for link in links:
        if '://' not in link:
            assert (SOURCE / link).is_file(), link


def test_no_development_history_in_the_product():
    """What the house grep for development history (a session or an issue followed by its
    number) and placeholders would find: nothing, in code, tests, docs, launch files,
    configuration and the README. The pattern's character classes keep this file out of its
    own matches."""
    pattern = re.compile(r'sessio[n] [0-9]|issu[e] [0-9]|not ye[t] built', re.IGNORECASE)
    files = [SOURCE / 'README.md'] + [p for d in PRODUCT for p in (SOURCE / d).rglob('*')
                                      if p.is_file() and p.suffix in ('.py', '.md', '.yaml')]
    hits = [f'{p.relative_to(SOURCE)}:{n}' for p in files
            for n, line in enumerate(p.read_text(errors='replace').splitlines(), 1)
            if pattern.search(line)]
    assert not hits, hits
