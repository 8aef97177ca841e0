from setuptools import find_packages, setup

package_name = 'nmr_msgs_util'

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
    description='Conversions, rosbag2 MCAP recording, replay, metrics and plots for nmr.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'record = nmr_msgs_util.record:main',
            'report = nmr_msgs_util.report:main',
            'play = nmr_msgs_util.play:main',
            'recover = nmr_msgs_util.recover:main',
            'live = nmr_msgs_util.live:main',
        ],
    },
)
