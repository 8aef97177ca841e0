from glob import glob

from setuptools import find_packages, setup

package_name = 'nmr_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/config', glob('config/*.xml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='nmr developers',
    maintainer_email='dev@nmr.invalid',
    description='Simulated non-ideal differential-drive robot and reference trajectories for nmr.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'diff_drive_sim = nmr_sim.plant_node:main',
            'reference_trajectory = nmr_sim.reference_node:main',
            'demo = nmr_sim.studies.demo:main',
            'sweep = nmr_sim.studies.sweep:main',
            'monte_carlo = nmr_sim.studies.monte_carlo:main',
            'reproduce = nmr_sim.studies.reproduce:main',
            'excite = nmr_sim.excite_node:main',
            'tune = nmr_sim.studies.tune:main',
            'identify = nmr_sim.studies.identify:main',
        ],
    },
)
