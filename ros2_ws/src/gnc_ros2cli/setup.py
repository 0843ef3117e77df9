from setuptools import find_packages, setup

package_name = 'gnc_ros2cli'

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
    description='A subset of the ros2 command line (run, topic list/echo/hz/info/pub, node list, service list/type/call, param list/get/set/dump/describe, interface list/show, bag info/play) for machines without ros2cli. Never installed over a real ros2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ros2 = gnc_ros2cli.main:main',
        ],
    },
)
