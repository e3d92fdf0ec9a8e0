from setuptools import find_packages, setup

package_name = 'nanopos_bringup'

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
    maintainer='nanopos developers',
    maintainer_email='nanopos@example.invalid',
    description=(
        'Scenarios, scripted launch, MCAP recorder and replayer, topic inspection and '
        'reports.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = nanopos_bringup.recorder_node:main',
            'bridge = nanopos_bringup.bridge_node:main',
            'container = nanopos_bringup.container:main',
            'nanopos = nanopos_bringup.cli:main',
        ],
    },
)
