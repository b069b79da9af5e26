from glob import glob

from setuptools import find_packages, setup

package_name = 'sauvim_thrusters'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name + '.ros': ['fastdds_profile.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config',
         glob('config/*.yaml') + glob('config/*.urdf.xacro')
         + [package_name + '/ros/fastdds_profile.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    # the node executables (bin/: see sauvim_thrusters/entry_points.py)
    scripts=sorted(glob('bin/*')),
    install_requires=['setuptools', 'numpy', 'pyyaml'],
    extras_require={'test': ['pytest'], 'plots': ['matplotlib']},
    zip_safe=True,
    maintainer='sauvim_thrusters developers',
    maintainer_email='sauvim-thrusters@example.com',
    description='Thrust allocation, amplifier simulation and wrench estimation for SAUVIM-like '
                'vehicles with redundant thrusters.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fit_thruster = sauvim_thrusters.tools.fit_thruster:main',
            'thruster_curve = sauvim_thrusters.tools.thruster_curve:main',
            'virtual_rig = sauvim_thrusters.tools.virtual_rig:main',
            'sauvim_demo = sauvim_thrusters.demo.sauvim_demo:main',
            'thruster_geometry = sauvim_thrusters.tools.thruster_geometry:main',
        ],
    },
)
