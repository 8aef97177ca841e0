import importlib.util
from pathlib import Path

from setuptools import find_packages, setup

package_name = 'nmr_controllers'

# the law table (standard library only) names every executable
_spec = importlib.util.spec_from_file_location(
    'law_table', Path(__file__).resolve().parent / package_name / 'law_table.py')
law_table = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(law_table)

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
    maintainer='nmr developers',
    maintainer_email='dev@nmr.invalid',
    description='Swappable outer-loop pose controllers for a velocity-controlled differential-drive robot.',
    license='Apache-2.0',
    entry_points={
        # One executable per law of the table, all the same base node (nmr_controllers.node).
        'console_scripts': [f'{row.executable} = nmr_controllers.executables:{row.name}'
                            for row in law_table.LAWS],
    },
)
