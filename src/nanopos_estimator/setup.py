from setuptools import find_packages, setup

package_name = 'nanopos_estimator'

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
        'Online parameter estimation: algebraic estimator with EWMA/EWMSTD re-initiation, '
        'RLS family.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'estimator = nanopos_estimator.estimator_node:main',
        ],
    },
)
