"""
Fast DDS ignores a process's own endpoints: what stays in a process is handed over.

rclcpp's intra-process manager delivers a publish to a subscription of the same
process by hand-over and drops the DDS copy of it (it knows the publisher's gid from
the message info).  rclpy's message info carries no gid, so here DDS is told not to
match the participant's own readers and writers at all: the Fast DDS participant
property ``fastdds.ignore_local_endpoints`` (one participant per rclpy context in
Jazzy, so per process).  Then a message published in the process reaches its own
subscriptions only by the hand-over (bus.py), a publisher's DDS
``get_subscription_count()`` counts only subscribers in other processes, and
messages from other processes arrive as before.  Graph introspection (``ros2 node
info``, ``ros2 topic info``) is unchanged: it reads discovery data, not matches.

The property is set through a Fast DDS XML profile given to the process in
``FASTRTPS_DEFAULT_PROFILES_FILE`` before rclpy.init: a file of the user's own
there is kept and the property added to its default participant profile.  Only for
rmw_fastrtps (the wheels' default); with another RMW the process runs without the
hand-over, everything over DDS as before (:func:`supported`).
"""

import os
import tempfile
import xml.etree.ElementTree as ET

PROPERTY = 'fastdds.ignore_local_endpoints'
ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
NS = 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'
PROFILE = 'pneumatic_pwm_ctrl_intra_process'


def supported(environ=None):
    """Tell whether the process's RMW is Fast DDS (RMW_IMPLEMENTATION unset or fastrtps)."""
    env = os.environ if environ is None else environ
    return env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') in (
        '', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


def _tag(elem):
    return elem.tag.split('}', 1)[-1]


def _child(parent, name, ns):
    for c in parent:
        if _tag(c) == name:
            return c
    return ET.SubElement(parent, f'{{{ns}}}{name}' if ns else name)


def profile_xml(user_xml=None):
    """
    Return Fast DDS profile XML whose default participant ignores its own endpoints.

    ``user_xml``: the text of a profiles file already in use; its default participant
    profile gets the property (one is added if it has none).  ValueError if it is not
    a Fast DDS profiles document.
    """
    if not user_xml:
        return (f'<?xml version="1.0" encoding="UTF-8" ?>\n'
                f'<dds xmlns="{NS}">\n  <profiles>\n'
                f'    <participant profile_name="{PROFILE}" is_default_profile="true">\n'
                f'      <rtps>\n        <propertiesPolicy>\n          <properties>\n'
                f'            <property><name>{PROPERTY}</name><value>true</value>'
                f'</property>\n'
                f'          </properties>\n        </propertiesPolicy>\n      </rtps>\n'
                f'    </participant>\n  </profiles>\n</dds>\n')
    try:
        root = ET.fromstring(user_xml)
    except ET.ParseError as exc:
        raise ValueError(f'not XML: {exc}') from None
    ns = root.tag[1:].split('}')[0] if root.tag.startswith('{') else ''
    if _tag(root) == 'dds':
        profiles = _child(root, 'profiles', ns)
    elif _tag(root) == 'profiles':
        profiles = root
    else:
        raise ValueError(f'root element <{_tag(root)}> is not <dds> or <profiles>')
    part = next((p for p in profiles if _tag(p) == 'participant'
                 and p.get('is_default_profile') == 'true'), None)
    if part is None:
        part = ET.SubElement(profiles, f'{{{ns}}}participant' if ns else 'participant',
                             {'profile_name': PROFILE, 'is_default_profile': 'true'})
    props = _child(_child(_child(part, 'rtps', ns), 'propertiesPolicy', ns), 'properties', ns)
    for prop in props:
        name = next((c for c in prop if _tag(c) == 'name'), None)
        if name is not None and (name.text or '').strip() == PROPERTY:
            _child(prop, 'value', ns).text = 'true'
            break
    else:
        prop = ET.SubElement(props, f'{{{ns}}}property' if ns else 'property')
        ET.SubElement(prop, f'{{{ns}}}name' if ns else 'name').text = PROPERTY
        ET.SubElement(prop, f'{{{ns}}}value' if ns else 'value').text = 'true'
    if ns:
        ET.register_namespace('', ns)
    return ET.tostring(root, encoding='unicode')


def install(environ=None):
    """
    Point ``FASTRTPS_DEFAULT_PROFILES_FILE`` at a profile with the property.

    Call before rclpy.init.  Return (path of the file to remove after init or None,
    a line saying what was done).  With another RMW nothing is done (path None).
    """
    env = os.environ if environ is None else environ
    if not supported(env):
        return None, (f'RMW {env.get("RMW_IMPLEMENTATION")}: no in-process hand-over, '
                      'every message over DDS')
    user = env.get(ENV) or env.get('FASTDDS_DEFAULT_PROFILES_FILE')
    text = None
    if user:
        with open(user) as f:
            text = f.read()
    fd, path = tempfile.mkstemp(prefix='pneumatic_dds_', suffix='.xml')
    with os.fdopen(fd, 'w') as f:
        f.write(profile_xml(text))
    env[ENV] = path
    how = f'added to {user}' if user else 'own profile'
    return path, f'Fast DDS ignores local endpoints ({PROPERTY}, {how})'


def restore(path, previous, environ=None):
    """Remove the generated file and restore the environment variable."""
    env = os.environ if environ is None else environ
    if path:
        try:
            os.unlink(path)
        except OSError:
            pass
    if previous is None:
        env.pop(ENV, None)
    else:
        env[ENV] = previous
