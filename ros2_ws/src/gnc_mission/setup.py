from setuptools import find_packages, setup

package_name = 'gnc_mission'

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
    maintainer='GNC simulation developers',
    maintainer_email='gnc-sim@example.com',
    description='The mission: the phase manager (detumble, rendezvous, hold) and the mission figures.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mission_manager = gnc_mission.node:main',
        ],
    },
)
