"""Build script of the crane_bringup ament_python package."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'crane_bringup'


def share_files(folder, pattern='*'):
    """Install every file of `folder` (if present) under share/<package>/<folder>."""
    files = [f for f in glob(os.path.join(folder, pattern)) if os.path.isfile(f)]
    return [(os.path.join('share', package_name, folder), files)] if files else []


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the fault relay test node's parameter schema (crane_common.parameter_schema)
    package_data={'crane_bringup.test_nodes': ['*_parameters.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ] + share_files('config') + share_files('launch')
      + share_files('urdf'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Crane lab maintainers',
    maintainer_email='crane-lab@example.org',
    description=(
        'Launch files, configuration and the crane command (run the lab, scenarios, '
        'record, plot, report).'
    ),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'crane = crane_bringup.cli:main',
            'container = crane_bringup.container:main',
            'plot_filters = crane_bringup.plot_filters:main',
            'fault_relay = crane_bringup.test_nodes.fault_relay:main',
        ],
    },
)
