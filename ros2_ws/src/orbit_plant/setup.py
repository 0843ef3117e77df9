from setuptools import find_packages, setup

package_name = 'orbit_plant'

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
    description='J2-perturbed orbit plant for the servicer and the target (issue 3).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'orbit_plant = orbit_plant.node:main',
        ],
    },
)
