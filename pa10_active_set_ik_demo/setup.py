# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import setup

package_name = 'pa10_active_set_ik_demo'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='pa10_active_set_ik maintainers',
    maintainer_email='maintainers@pa10-active-set-ik.invalid',
    description="The paper's line and circle tasks through ik_node, with tables and figures.",
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'paper_demo = pa10_active_set_ik_demo.paper_demo:main',
        ],
    },
)
