from setuptools import find_packages, setup

package_name = 'gnc_sim'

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
    description='Sim-time clock (lockstep, paced, fast), the lockstep participant protocol, the launch-free orchestrator and a small demo graph.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_clock = gnc_sim.clock.node:main',
            'demo_plant = gnc_sim.demo.plant_node:main',
            'demo_controller = gnc_sim.demo.controller_node:main',
        ],
    },
)
