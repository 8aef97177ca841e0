from setuptools import find_packages, setup

package_name = 'nmr_controllers'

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
        'console_scripts': [
            # One executable per law, all the same base node (nmr_controllers.node).
            'geometric_tracker = nmr_controllers.executables:geometric_tracker',
            'kanayama_tracker = nmr_controllers.executables:kanayama_tracker',
            'smc_tracker = nmr_controllers.executables:smc_tracker',
            'smc_stabilizer = nmr_controllers.executables:smc_stabilizer',
            'hgo_smc_tracker = nmr_controllers.executables:hgo_smc_tracker',
        ],
    },
)
