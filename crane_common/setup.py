"""Build script of the crane_common ament_python package."""

from setuptools import find_packages, setup

package_name = 'crane_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Crane lab maintainers',
    maintainer_email='crane-lab@example.org',
    description=(
        'Node plumbing every crane lab node package shares: validated parameters, QoS '
        'profiles, the run loop, diagnostics, CDR views, stamp ordering, Fast DDS settings.'
    ),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
)
