# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
from glob import glob

from setuptools import setup

package_name = 'pa10_active_set_ik'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name, package_name + '.ik', package_name + '.ros'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/urdf', glob('urdf/*')),
        ('share/' + package_name + '/launch', glob('launch/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='pa10_active_set_ik maintainers',
    maintainer_email='maintainers@pa10-active-set-ik.invalid',
    description='Active-set inverse kinematics for the PA-10 under joint limits.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'ik_node = pa10_active_set_ik.ros.main:main',
            'mock_arm = pa10_active_set_ik.ros.mock_arm:main',
        ],
    },
)
