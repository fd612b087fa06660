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

"""Install rangeguide_ros as an ament_python package (``colcon build``)."""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'rangeguide_ros'

EXECUTABLES = {
    'pursuer': 'rangeguide_ros.nodes.pursuer:main',
    'target_sim': 'rangeguide_ros.nodes.target_sim:main',
    'plant': 'rangeguide_ros.nodes.plant:main',
    'trio': 'rangeguide_ros.nodes.trio:main',
    'recorder': 'rangeguide_ros.nodes.recorder:main',
    'check': 'rangeguide_ros.tools.check:main',
    'tune': 'rangeguide_ros.tools.tune:main',
    'montecarlo': 'rangeguide_ros.tools.montecarlo:main',
    'replay': 'rangeguide_ros.nodes.replay:main',
    'simulate': 'rangeguide_ros.tools.simulate:main',
    'plot': 'rangeguide_ros.tools.bagtools:main_plot',
    'metrics': 'rangeguide_ros.tools.bagtools:main_metrics',
    'repair': 'rangeguide_ros.tools.bagtools:main_repair',
    'regress': 'rangeguide_ros.tools.regress:main',
    'falsify': 'rangeguide_ros.tools.falsify:main',
    'calibrate': 'rangeguide_ros.tools.calibrate:main',
    'csv2bag': 'rangeguide_ros.tools.csv2bag:main',
    'layout': 'rangeguide_ros.tools.layout:main',
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={PACKAGE: ['py.typed']},      # PEP 561: the package's annotations are checked
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml'))),
        (f'share/{PACKAGE}/launch', sorted(glob('launch/*.launch.py'))),
        (f'share/{PACKAGE}/foxglove', sorted(glob('foxglove/*.json'))),
        *[(f'share/{PACKAGE}/{d}', sorted(glob(f'{d}/*')))
          for d in sorted(glob('bags/*')) if Path(d).is_dir()],
        (f'share/{PACKAGE}/bags', sorted(p for p in glob('bags/*') if Path(p).is_file())),
    ],
    install_requires=['setuptools'],
    zip_safe=False,       # PEP 561: a type checker reads py.typed from the installed tree
    maintainer='rangeguide_ros developers',
    maintainer_email='rangeguide@example.com',
    description='Range-only sliding-mode target following (Matveev, Teimoori, Savkin 2009).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [f'{name} = {target}' for name, target in EXECUTABLES.items()],
    },
)
