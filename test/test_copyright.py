# Copyright 2026 The rangeguide_ros developers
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

"""
The package's licence: LICENSE, CONTRIBUTING.md and the notice at the top of every file.

`ament_copyright` (a test_depend) has no PyPI wheel, so on this machine the checks below
apply its rules themselves: a `.py` file (outside folders starting with `.` or `_`) opens,
after any shebang or coding line, with a comment block holding a `Copyright YEAR NAME`
line followed by the Apache-2.0 notice; a repository root holds the licence text in
`LICENSE` and the contribution terms in `CONTRIBUTING.md`. Where `ament_copyright` is
installed (a Jazzy install) it runs over the same tree as well.
"""

import hashlib
import importlib.util
import os
from pathlib import Path
import re

from conftest import ROOT
import pytest

# sha256 of the Apache License 2.0 text with its whitespace collapsed (the text as the
# Apache Software Foundation publishes it, appendix included)
APACHE2_SHA256 = '0ffddef9e48f8a09aed5caf2d44f7ba1c1be2d9b8e0a6f693b1635b2d5566645'
COPYRIGHT = re.compile(r'^copyright(?:\s+\(c\))?\s+\d{4}(?:-\d{4})?(?:,\s*\d{4}(?:-\d{4})?)*,?'
                       r'\s+\S[^\n]*$', re.IGNORECASE | re.MULTILINE)


def _flat(text: str) -> str:
    return ' '.join(text.split())


def _notice() -> str:
    """Return the notice the licence's appendix tells a work to carry, without its first line."""
    text = (ROOT / 'LICENSE').read_text(encoding='utf-8')
    start = text.index('Licensed under the Apache License, Version 2.0')
    last = 'limitations under the License.'
    end = text.index(last, start) + len(last)
    return _flat(text[start:end])


def _sources(root: Path) -> list:
    found = []
    for folder, dirs, files in os.walk(root):
        if 'AMENT_IGNORE' in dirs + files:
            dirs[:] = []
            continue
        dirs[:] = sorted(d for d in dirs if d[0] not in '._')
        found += [Path(folder) / f for f in sorted(files) if f.endswith('.py')]
    return found


def _header_block(text: str) -> str:
    """Return the first comment block after any shebang or coding line, comment marks off."""
    lines = text.splitlines()
    while lines and lines[0].startswith('#') and (
            lines[0].startswith('#!') or 'coding:' in lines[0] or 'coding=' in lines[0]):
        lines.pop(0)
    while lines and not lines[0].strip():
        lines.pop(0)
    block = []
    for line in lines:
        if not line.startswith('#'):
            break
        block.append(line[2:] if line.startswith('# ') else line[1:])
    return '\n'.join(block)


def header_problem(text: str, notice: str) -> str:
    """Return why a file's header fails the rules, or '' when it passes."""
    block = _header_block(text)
    match = COPYRIGHT.search(block)
    if not match:
        return 'could not find copyright notice'
    if notice not in _flat(block[match.end():]):
        return 'copyright notice without the Apache-2.0 licence text after it'
    return ''


def test_the_licence_file_is_the_apache_2_text():
    text = (ROOT / 'LICENSE').read_text(encoding='utf-8')
    assert hashlib.sha256(_flat(text).encode()).hexdigest() == APACHE2_SHA256


def test_the_package_manifest_and_setup_name_the_same_licence():
    assert '<license>Apache-2.0</license>' in (ROOT / 'package.xml').read_text()
    assert "license='Apache-2.0'" in (ROOT / 'setup.py').read_text()


def test_the_contribution_terms_quote_the_licence():
    text = _flat((ROOT / 'CONTRIBUTING.md').read_text(encoding='utf-8'))
    assert 'Any contribution that you make to this repository will be under the Apache 2 ' \
           'License' in text
    section = _flat((ROOT / 'LICENSE').read_text(encoding='utf-8')).split(
        '5. Submission of Contributions.')[1].split(' 6. ')[0]
    assert '5. Submission of Contributions.' + section in text


@pytest.mark.copyright
@pytest.mark.linter
def test_every_python_file_carries_the_notice():
    notice = _notice()
    files = _sources(ROOT)
    assert len(files) > 100, 'the walk found too few files: %d' % len(files)
    problems = ['%s: %s' % (f.relative_to(ROOT), p) for f in files
                if (p := header_problem(f.read_text(encoding='utf-8'), notice))]
    assert not problems, '\n'.join(problems)


def test_the_header_check_refuses_a_missing_or_cut_notice():
    notice = _notice()
    good = (ROOT / 'rangeguide_ros' / 'core' / 'guidance' / 'law.py').read_text(encoding='utf-8')
    assert header_problem(good, notice) == ''
    assert header_problem('#!/usr/bin/env python3\n' + good, notice) == ''
    assert header_problem('"""No notice."""\n', notice) == 'could not find copyright notice'
    no_year = good.replace('Copyright 2026', 'Copyright', 1)
    assert header_problem(no_year, notice) == 'could not find copyright notice'
    cut = good.replace('# limitations under the License.\n', '', 1)
    assert header_problem(cut, notice).startswith('copyright notice without')


@pytest.mark.copyright
@pytest.mark.linter
@pytest.mark.skipif(importlib.util.find_spec('ament_copyright') is None,
                    reason='ament_copyright is not installed (no PyPI wheel); the checks above '
                           'apply its rules')
def test_ament_copyright():
    from ament_copyright.main import main
    assert main(argv=[str(ROOT), str(ROOT / 'test')]) == 0, 'Found copyright errors'
