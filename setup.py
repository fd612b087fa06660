"""Install rangeguide_ros as an ament_python package (``colcon build``)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'rangeguide_ros'

EXECUTABLES = {
    'pursuer': 'rangeguide_ros.nodes.pursuer:main',
    'target_sim': 'rangeguide_ros.nodes.target_sim:main',
    'plant': 'rangeguide_ros.nodes.plant:main',
    'trio': 'rangeguide_ros.nodes.trio:main',
    'simulate': 'rangeguide_ros.tools.simulate:main',
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='rangeguide_ros developers',
    maintainer_email='rangeguide@example.com',
    description='Range-only sliding-mode target following (Matveev, Teimoori, Savkin 2009).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [f'{name} = {target}' for name, target in EXECUTABLES.items()],
    },
)
