from setuptools import find_packages, setup

package_name = 'detumble_ctrl'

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
    description='Magnetorquer detumbling controller: rate feedback and B-dot laws with coil saturation (issue 4).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'detumble_ctrl = detumble_ctrl.node:main',
        ],
    },
)
