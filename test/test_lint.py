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

"""The ROS-standard lint checks, over the package, its tests and setup.py."""

from conftest import ROOT
import pytest

PATHS = [str(ROOT / d) for d in ('rangeguide_ros', 'test', 'bench', 'launch', 'setup.py')]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    from ament_flake8.main import main_with_errors
    rc, errors = main_with_errors(argv=PATHS)
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    from ament_pep257.main import main
    rc = main(argv=PATHS)
    assert rc == 0, 'Found code style errors / warnings'


# the type checker holds the line on the pure core and the parameter layer (setup.cfg [mypy])
TYPED = [str(ROOT / 'rangeguide_ros' / d) for d in ('core', 'params')]


@pytest.mark.linter
def test_mypy():
    from mypy import api
    out, err, rc = api.run(['--config-file', str(ROOT / 'setup.cfg'), '--no-incremental',
                            *TYPED])
    assert rc == 0, out + err
