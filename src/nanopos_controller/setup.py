from setuptools import find_packages, setup

package_name = 'nanopos_controller'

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
        'Control-law kernels, tuning rules, stability checks, the controller and '
        'supervisor nodes.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller = nanopos_controller.controller_node:main',
            'supervisor = nanopos_controller.supervisor_node:main',
        ],
    },
)
