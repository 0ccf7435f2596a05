# Copyright 2026 omni_relay_controller maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Every relative link of README.md and docs/**.md reaches a file (and its heading).

A link is ``[text](target)`` or ``![alt](target)`` outside code; ``target`` with a scheme
(``https:``, ``mailto:``) is not checked. ``path#anchor`` must name an existing file whose
headings give that anchor the way GitHub makes it (lower case, punctuation dropped, spaces
to hyphens, ``-1``, ``-2`` for repeats); ``#anchor`` alone is a heading of the same file.
Documentation paths cited in the sources (``docs/....md``) must exist too, and so must the
tests the pages cite (``test/test_x.py``, ``test_x.py::test_name``, and a following
``::test_other`` of the same file).
"""

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

LINK = re.compile(r'!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+"[^"]*")?\s*\)')
FENCE = re.compile(r'^\s*(```|~~~)')
INLINE_CODE = re.compile(r'(`+)(?:(?!\1).)+\1')
HEADING = re.compile(r'^(#{1,6})\s+(.*?)\s*#*\s*$')
SCHEME = re.compile(r'^[a-zA-Z][a-zA-Z0-9+.-]*:')
CITED_DOC = re.compile(r'\b(docs/[\w./-]+\.md)\b')
CITED_TEST = re.compile(r'(?:\b(test_\w+\.py)|(?<![\w.>])(?=::test))(?:::(test\w*))?')


def documentation_files(root):
    """README.md and every Markdown page under docs/."""
    pages = [root / 'README.md'] if (root / 'README.md').exists() else []
    return pages + sorted((root / 'docs').rglob('*.md'))


def prose_lines(text, keep_code=False):
    """(line number, line) of the lines outside fenced code, inline code removed unless kept."""
    fenced = False
    for number, line in enumerate(text.splitlines(), start=1):
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            yield number, line if keep_code else INLINE_CODE.sub('', line)


def slug(heading):
    """Anchor that GitHub gives a heading with this text."""
    text = re.sub(r'!?\[([^\]]*)\]\([^)]*\)', r'\1', heading)   # a link keeps its text
    text = text.replace('`', '').strip().lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(path):
    """Every anchor the headings of a Markdown file give."""
    seen = {}
    found = set()
    for _, line in prose_lines(path.read_text(encoding='utf-8'), keep_code=True):
        match = HEADING.match(line)
        if not match:
            continue
        base = slug(match.group(2))
        count = seen.get(base, 0)
        seen[base] = count + 1
        found.add(base if count == 0 else f'{base}-{count}')
    return found


def broken_links(root):
    """'file:line: target (reason)' for every relative link that does not resolve."""
    problems = []
    for page in documentation_files(root):
        for number, line in prose_lines(page.read_text(encoding='utf-8')):
            for match in LINK.finditer(line):
                target = match.group(1)
                if SCHEME.match(target):
                    continue
                path_part, _, anchor = target.partition('#')
                resolved = (page.parent / path_part).resolve() if path_part else page
                where = f'{page.relative_to(root)}:{number}: {target}'
                if not resolved.exists():
                    problems.append(f'{where} (no such file)')
                elif anchor and resolved.suffix == '.md' and anchor not in anchors(resolved):
                    problems.append(f'{where} (no heading gives #{anchor})')
    return problems


def missing_cited_docs(root):
    """'file:line: docs/x.md' for every docs/ page a source file cites that does not exist."""
    problems = []
    sources = [p for d in ('omni_msgs_config', 'omni_relay_controller', 'omni_sim_plant',
                           'test', 'bench', 'launch', 'config')
               for p in sorted((root / d).rglob('*')) if p.suffix in ('.py', '.yaml')
               and p.name != pathlib.Path(__file__).name]
    sources += [root / 'Makefile', root / '.ci' / 'run']
    for source in sources:
        if not source.is_file():
            continue
        for number, line in enumerate(source.read_text(encoding='utf-8').splitlines(), 1):
            for cited in CITED_DOC.findall(line):
                if not (root / cited).exists():
                    problems.append(f'{source.relative_to(root)}:{number}: {cited}')
    return problems


def missing_cited_tests(root):
    """'page:line: test' for every cited test file or test function that does not exist."""
    problems = []
    for page in documentation_files(root):
        current = None
        for number, line in enumerate(page.read_text(encoding='utf-8').splitlines(), 1):
            for match in CITED_TEST.finditer(line):
                name, function = match.groups()
                if name:
                    current = root / 'test' / name
                    if not current.is_file():
                        problems.append(f'{page.relative_to(root)}:{number}: test/{name}')
                        current = None
                        continue
                if function and current is not None and not re.search(
                        rf'^def {function}\b', current.read_text(encoding='utf-8'), re.M):
                    problems.append(f'{page.relative_to(root)}:{number}: '
                                    f'{current.name}::{function}')
    return problems


def test_every_relative_link_resolves():
    assert documentation_files(ROOT), 'no README.md or docs/ found'
    assert broken_links(ROOT) == []


def test_every_cited_docs_page_exists():
    assert missing_cited_docs(ROOT) == []


def test_every_cited_test_exists():
    assert missing_cited_tests(ROOT) == []


def test_slug_is_githubs():
    # Anchors GitHub gives these headings (checked by hand on rendered pages).
    assert slug('Set up and run') == 'set-up-and-run'
    assert slug('Theorem 1: `check_gains`') == 'theorem-1-check_gains'
    assert slug('5. Every law on both engines: model (2) and the MuJoCo robot') == \
        '5-every-law-on-both-engines-model-2-and-the-mujoco-robot'
    assert slug('Bags: `record`, `replay`, `analyze_bag`') == 'bags-record-replay-analyze_bag'


@pytest.fixture
def tree(tmp_path):
    (tmp_path / 'docs' / 'guide').mkdir(parents=True)
    (tmp_path / 'docs' / 'figures').mkdir()
    (tmp_path / 'docs' / 'figures' / 'a.png').write_bytes(b'')
    (tmp_path / 'docs' / 'guide' / 'page.md').write_text(
        '# Page\n\n## Two words\n\n## Two words\n\n## Run `sim`\n\n'
        'See [up](../../README.md#top).\n'
        '![fig](../figures/a.png)\n', encoding='utf-8')
    (tmp_path / 'README.md').write_text(
        '# Top\n\n[guide](docs/guide/page.md#two-words-1) [web](https://example.org/x.md)\n'
        '[run](docs/guide/page.md#run-sim)\n'
        '```sh\n[not a link](nowhere.md)\n```\n`[code](nowhere.md)`\n', encoding='utf-8')
    return tmp_path


def test_the_checker_passes_a_sound_tree(tree):
    assert broken_links(tree) == []


def test_the_checker_catches_a_missing_file(tree):
    page = tree / 'docs' / 'guide' / 'page.md'
    page.write_text(page.read_text(encoding='utf-8') + '[gone](../reference/gone.md)\n',
                    encoding='utf-8')
    assert broken_links(tree) == ['docs/guide/page.md:11: ../reference/gone.md (no such file)']


def test_the_checker_catches_a_missing_image(tree):
    (tree / 'docs' / 'figures' / 'a.png').unlink()
    assert broken_links(tree) == ['docs/guide/page.md:10: ../figures/a.png (no such file)']


def test_the_checker_catches_a_missing_anchor(tree):
    readme = tree / 'README.md'
    readme.write_text(readme.read_text(encoding='utf-8').replace('two-words-1', 'two-words-2'),
                      encoding='utf-8')
    assert broken_links(tree) == [
        'README.md:3: docs/guide/page.md#two-words-2 (no heading gives #two-words-2)']


def test_the_checker_catches_a_missing_cited_page(tree):
    (tree / 'test').mkdir()
    (tree / 'test' / 'test_x.py').write_text('# see docs/guide/page.md and docs/old.md\n',
                                             encoding='utf-8')
    assert missing_cited_docs(tree) == ['test/test_x.py:1: docs/old.md']


def test_the_checker_catches_a_missing_cited_test(tree):
    (tree / 'test').mkdir()
    (tree / 'test' / 'test_x.py').write_text('def test_a():\n    pass\n', encoding='utf-8')
    page = tree / 'docs' / 'guide' / 'page.md'
    page.write_text('`test/test_x.py::test_a`, `::test_b`; `test_y.py`\n', encoding='utf-8')
    assert missing_cited_tests(tree) == ['docs/guide/page.md:1: test_x.py::test_b',
                                         'docs/guide/page.md:1: test/test_y.py']
