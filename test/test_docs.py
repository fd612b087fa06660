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

"""The documentation is current: the generated parameter page, README links and layout."""

import json
from pathlib import Path
import re

from conftest import ROOT
from rangeguide_ros.tools import layout
from rangeguide_ros.tools.paramdoc import render

README = (ROOT / 'README.md').read_text()


def test_parameter_page_is_generated_from_the_current_specs():
    assert (ROOT / 'docs' / 'parameters.md').read_text() == render(), \
        'docs/parameters.md is stale: run `make docs`'


def test_the_shipped_layouts_are_generated_from_the_current_code():
    shipped = {'layout.json': layout.simulation_layout(),
               'robot_layout.json': layout.robot_layout()}
    for name, expected in shipped.items():
        assert (ROOT / 'foxglove' / name).read_text() == layout.render(expected), \
            f'foxglove/{name} is stale: run `make docs`'
    assert sorted(p.name for p in (ROOT / 'foxglove').iterdir()) == sorted(shipped)


def test_readme_is_a_front_door():
    assert len(README.encode()) < 8000
    for command in ('make demo', 'make test'):
        assert command in README


def test_every_link_of_the_readme_and_docs_leads_somewhere():
    pages = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
    for page in pages:
        for target in re.findall(r'\]\(([^)#]+)\)', page.read_text()):
            if not target.startswith('http'):
                assert (page.parent / target).exists(), (page.name, target)


def _layout_rows():
    table = README.split('## Layout', 1)[1].split('\n## ', 1)[0]
    return re.findall(r'^\| `([^`]+)` \| (.*) \|$', table, re.M)


def test_layout_table_matches_the_tree():
    rows = _layout_rows()
    listed = {path.rstrip('/') for path, _ in rows}
    for path in listed:
        assert (ROOT / path).exists(), f'README layout names {path}, which does not exist'
    package = ROOT / 'rangeguide_ros'
    wanted = {str(p.relative_to(ROOT)) for p in package.rglob('*')
              if '__pycache__' not in p.parts and p.name != '__init__.py'
              and (p.is_dir() or p.parent == package)}
    wanted |= {d for d in ('config', 'bags', 'bench', 'docs', 'test', 'launch', 'foxglove')
               if (ROOT / d).is_dir()}
    assert wanted <= listed, f'missing from the README layout: {sorted(wanted - listed)}'
    # the modules named in a package's row are that package's modules, all of them
    for path, what in rows:
        if path.endswith('/') and (ROOT / path / '__init__.py').exists():
            named = set(re.findall(r'`(\w+)`', what))
            modules = {p.stem for p in (ROOT / path).glob('*.py') if p.stem != '__init__'}
            if named & modules:
                assert named >= modules, (path, sorted(modules - named))


def test_the_reference_bag_table_quotes_the_stored_figures():
    text = (ROOT / 'docs' / 'recording.md').read_text()
    for bag in ('paper_steady', 'paper_maneuver', 'noisy_uwb'):
        stored = json.loads((ROOT / 'bags' / f'{bag}.json').read_text())
        m = stored['metrics']
        row = (f"| {bag} | {stored['size_bytes'] / 1e6:.2f} MB | {m['settle_time']:.2f} s "
               f"(+-{m['band']:.2f} m) | {m['steady_rms']:.4f} m | {m['steady_max']:.4f} m |")
        assert row in text, f'docs/recording.md should have the row {row}'


def test_the_readme_cost_figures_are_the_committed_bench_run():
    """The README quotes the ROS-layer figures of bench/results.json, rounded as printed."""
    r = json.loads((ROOT / 'bench' / 'results.json').read_text())
    trio, cpu, over = r['trio'], r['cpu_per_message'], r['overload']['pursuer (events)']
    text = ' '.join((ROOT / 'README.md').read_text().split())
    ratio = 'pursuer (events) / relay (events)'
    expected = [f'{trio["one process (events)"]["stepping_rtf"]:.1f}x real time in one process',
                f'{trio["three processes (events)"]["stepping_rtf"]:.1f}x as three',
                f'{cpu["50 Hz"]["ratios"][ratio]:.2f}x (50 Hz)',
                f'{cpu["1000 Hz"]["ratios"][ratio]:.2f}x (1 kHz)',
                f'lag p50 {over["p50_ms"]:.2f} ms, p99 {over["p99_ms"]:.1f} ms']
    for phrase in expected:
        assert phrase in text, phrase


def test_the_readme_matrix_figures_are_the_committed_bench_run():
    """The README's matrix figures: over every seed set, the Table I case, the d' bound."""
    rows = json.loads((ROOT / 'bench' / 'results.json').read_text())['matrix']
    runs = [run for r in rows for run in r['sets']]
    table_i = next(r for r in rows if r['case'] == 's0.05@20/sinusoidal/d0=2/table1/ideal')

    def ratio(rate):
        return rate[0] / rate[1]
    accelerating = [ratio(r['rates']['default']) for r in runs
                    if r['noisy'] and r['rates']['default'][2] >= 0.005]
    worst = max(runs, key=lambda r: r['default_steady_rms'])
    text = ' '.join((ROOT / 'README.md').read_text().split())
    for phrase in (f'each on {len(table_i["sets"])} seed sets',
                   f'the worst steady RMS of |d - d0| is {worst["default_steady_rms"]:.3f} m',
                   f'range-only Kalman filter: {worst["kalman_cv_steady_rms"]:.3f} m',
                   f'holds {table_i["default_steady_rms"]:.3f} m on the mean set, '
                   f'{table_i["worst_default_steady_rms"]:.3f} m on the worst',
                   f'(range-only: {table_i["kalman_cv_steady_rms"]:.3f} m)',
                   f"d' error {ratio(table_i['rates']['default']):.2f}x the posterior "
                   'Cramer-Rao bound under a Singer prior',
                   f'(worst set {table_i["worst_rates_ratio"]["default"]:.2f}x; '
                   f'worst {max(accelerating):.2f}x with an accelerating target)',
                   f'{ratio(table_i["turn_rates"]["default"]):.2f}x under a turn-rate prior '
                   f'(worst set {table_i["worst_turn_rates_ratio"]["default"]:.2f}x)',
                   f'{sum(1 for r in rows if r["failed"])} cases miss a bar on some set'):
        assert phrase in text, phrase
    # a bar holds only where it holds on every set
    for r in rows:
        missed = {bar for run in r['sets'] for bar, (margin, _) in run['margins'].items()
                  if margin > 1.0}
        assert set(r['failed']) == missed, r['case']


def test_the_readme_rates_claim_is_the_committed_rates_rows():
    # "in 10 000 runs of each shipped file and N matrix cases no collision, no runaway"
    text = ' '.join(README.split())
    n = int(re.search(r'10 000 runs of each shipped file and (\d+) matrix cases no '
                      r'collision, no runaway', text).group(1))
    rows = [row for path in sorted((ROOT / 'bench' / 'rates').glob('*/rates.json'))
            for row in json.loads(path.read_text())]
    whole = [r for r in rows if r['runs'] >= 10000 and not r.get('interrupted')]
    assert all(r['collision']['count'] == 0 and r['runaway']['count'] == 0 for r in whole)
    assert sum('case' in r for r in whole) == n
    files = {Path(r['params']).name for r in whole if 'params' in r}
    assert {p.name for p in (ROOT / 'config').glob('*.yaml')} <= files


def test_the_testing_page_names_every_test_file():
    page = (ROOT / 'docs' / 'testing.md').read_text(encoding='utf-8')
    missing = sorted(f.name for f in (ROOT / 'test').glob('test_*.py')
                     if f'`{f.name}`' not in page)
    assert not missing, f'docs/testing.md does not list {missing}'
