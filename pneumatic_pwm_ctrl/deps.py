"""
Every third-party import of the package and the rosdep key that installs it.

``IMPORTS`` maps a top-level import name to a :class:`Dep`: the rosdep key
declared in package.xml (``key``), the PyPI name setup.py / requirements-dev.txt
use (``pip``), or, for a module that arrives with another dependency, the import
that brings it (``via``).  ``note`` says why an entry is special.  Keys are
those of rosdistro's rosdep/base.yaml and rosdep/python.yaml (ROS 2 packages go
by their package name).  A key ending in ``-pip`` is a rosdep pip rule: rosdep
installs it with pip because no OS package exists (such a package cannot be
released on the ROS build farm).

test/test_dependencies.py parses every .py file of the package and of test/
(ast: module-level and function-level imports) and checks that every
third-party import is here, that its key is an exec_depend of package.xml (a
test_depend is enough for an import that only test/ makes) and that
package.xml declares nothing no code imports.  No rclpy import here.
"""

from collections import namedtuple

#: key: rosdep key or None; pip: PyPI name or None; via: the import whose
#: dependency brings this one, or None; optional: the package works without it
#: (so pip's install_requires need not hold it); note: why the entry is special.
Dep = namedtuple('Dep', 'key pip via optional note')
Dep.__new__.__defaults__ = (None, None, False, '')

IMPORTS = {
    # ROS 2 packages (the key is the package name).
    'rclpy': Dep('rclpy'),
    'rcl_interfaces': Dep('rcl_interfaces'),
    'builtin_interfaces': Dep('builtin_interfaces'),
    'std_msgs': Dep('std_msgs'),
    'std_srvs': Dep('std_srvs', note='controllers: ~/clear_fault; valve side: '
                    '~/emergency_stop, ~/clear_emergency_stop (std_srvs/srv/Trigger)'),
    'lifecycle_msgs': Dep('lifecycle_msgs', note='plant_sim, valve_driver, sensor_driver are '
                          'rclpy lifecycle nodes (rclpy.lifecycle)'),
    'sensor_msgs': Dep('sensor_msgs'),
    'geometry_msgs': Dep('geometry_msgs'),
    'trajectory_msgs': Dep('trajectory_msgs'),
    'diagnostic_msgs': Dep('diagnostic_msgs'),
    'rosgraph_msgs': Dep('rosgraph_msgs'),
    'ament_index_python': Dep('ament_index_python'),
    'launch': Dep('launch', optional=True,
                  note='the launch files only (launcher/launch_files.py, ros2 launch); not on '
                       'PyPI: a ROS install brings it, pneumatic_graph does not need it'),
    'ament_flake8': Dep('ament_flake8'),
    'ament_pep257': Dep('ament_pep257'),
    # Python packages with an OS package behind the rosdep key.
    'numpy': Dep('python3-numpy', 'numpy'),
    'scipy': Dep('python3-scipy', 'scipy'),
    'numba': Dep('python3-numba', 'numba', optional=True,
                 note='optional speed-up: core/_jit.py falls back to plain Python'),
    'matplotlib': Dep('python3-matplotlib', 'matplotlib'),
    'jinja2': Dep('python3-jinja2', 'jinja2',
                  note='pneumatic_reproduce: the report template (analysis/templates)'),
    'yaml': Dep('python3-yaml', 'pyyaml'),
    'ruamel': Dep('python3-ruamel.yaml', 'ruamel.yaml'),
    'gpiod': Dep('python3-libgpiod', 'gpiod', optional=True,
                 note='valve_driver only (real valves); needs the libgpiod v2 API '
                      '(gpiod.request_lines): Debian 12 ships v1.6, so there use '
                      'pip gpiod>=2'),
    'distributed': Dep('python3-distributed', 'distributed', optional=True,
                       note='--dask of pneumatic_identify / pneumatic_reproduce only '
                            '(core/loop/executors.py); pip: the dask extra, dask[distributed]'),
    'rich': Dep('python3-rich', 'rich', optional=True,
                note='the progress line on a terminal (progress.py); a plain line without'),
    'pytest': Dep('python3-pytest', 'pytest'),
    'hypothesis': Dep('python3-hypothesis', 'hypothesis'),
    'catkin_pkg': Dep('python3-catkin-pkg-modules', 'catkin-pkg',
                      note='tests: validates package.xml as colcon and rosdep read it'),
    'urdf_parser_py': Dep('urdfdom_py', 'urdf-parser-py',
                          note='tests: parses the generated URDF (ROS package urdfdom_py)'),
    # pip only: rosdep installs it with pip (no OS package).
    'rosbags': Dep('python3-rosbags-pip', 'rosbags', note='pip only'),
    # Installed with another dependency: no key of their own.
    'lz4': Dep(None, 'lz4', 'rosbags', note='reading lz4-compressed bags; a rosbags '
                                            'requirement'),
    'cloudpickle': Dep(None, 'cloudpickle', 'distributed',
                       note="tests: the Dask workers get the test module's jobs by value"),
    'backports': Dep(None, 'backports.zstd', 'rosbags',
                     note='reading zstd-compressed bags before Python 3.14; a rosbags '
                          'requirement'),
}

#: Standard-library modules of newer Pythons than the oldest supported one.
STDLIB_EXTRA = frozenset({'compression'})  # compression.zstd: Python >= 3.14


def rosdep_keys():
    """Return the sorted rosdep keys of the map (what package.xml may declare)."""
    return sorted({d.key for d in IMPORTS.values() if d.key})
