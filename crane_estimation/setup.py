"""Build script of the crane_estimation ament_python package."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'crane_estimation'


def share_files(folder, pattern='*'):
    """Install every file of `folder` (if present) under share/<package>/<folder>."""
    files = [f for f in glob(os.path.join(folder, pattern)) if os.path.isfile(f)]
    return [(os.path.join('share', package_name, folder), files)] if files else []


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the node parameter schemas and preset files (crane_common.parameter_schema)
    package_data={package_name: ['*_parameters.yaml', '*_thesis.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ] + share_files('config') + share_files('launch') + share_files('urdf'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Crane lab maintainers',
    maintainer_email='crane-lab@example.org',
    description=(
        'Sensor driver (ADC counts to SI) and estimator (low-pass and Kalman filters with '
        'gyro-bias estimation) of the crane lab.'
    ),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'sensor_driver = crane_estimation.sensor_driver_node:main',
            'estimator = crane_estimation.estimator_node:main',
        ],
    },
)
