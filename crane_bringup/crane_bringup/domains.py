"""Private ROS domains on a shared host: leased domain ids and isolated environments.

Used by the test harness (``crane_bringup.testing``) and by ``crane scenario``,
which run node graphs that must neither see nor disturb other ROS processes on
the same machine.
"""

import fcntl
import os
import tempfile

#: Domain ids used by tests.  Below 233 (port formula); above the ids people use by hand.
DOMAIN_ID_RANGE = range(120, 230)
_LOCK_DIR = os.path.join(tempfile.gettempdir(), 'crane_lab_ros_domains')
_leases_taken = [0]


class DomainLease:
    """An exclusive lease on one ROS domain id, held with an flock until released."""

    def __init__(self, preferred=None):
        os.makedirs(_LOCK_DIR, exist_ok=True)
        # Successive leases of one process move on to the next id, so a test never
        # meets the discovery ghosts of the previous test's processes.
        start = preferred if preferred is not None else os.getpid() * 7 + _leases_taken[0]
        _leases_taken[0] += 1
        ids = list(DOMAIN_ID_RANGE)
        offset = start % len(ids)
        for domain_id in ids[offset:] + ids[:offset]:
            handle = open(os.path.join(_LOCK_DIR, '%d.lock' % domain_id), 'w')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain_id = domain_id
            self._handle = handle
            return
        raise RuntimeError('no free ROS domain id in %s' % DOMAIN_ID_RANGE)

    def release(self):
        """Give the domain id back."""
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None


#: Environment variables naming a Fast DDS XML profile file (Fast DDS 2.x reads the first,
#: 3.x the second).
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def discovery_profile_path():
    """Return the lab's Fast DDS profile (config/fastdds_discovery.xml) or None.

    It sets the discovery timing and keeps user data on UDP 127.0.0.1 (its comment says
    why).
    """
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory('crane_bringup'),
                                       'config', 'fastdds_discovery.xml'))
    except Exception:  # noqa: BLE001 - not installed: the source tree's copy
        pass
    candidates.append(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(
        __file__))), 'config', 'fastdds_discovery.xml'))
    for path in candidates:
        if os.path.isfile(path):
            return path
    return None


def with_discovery_profile(env):
    """Add the lab's discovery profile to ``env`` unless it names a profile file already.

    Fast DDS's default discovery timing let two lab nodes started a second apart find each
    other only ~3 s later; the profile makes it tens of milliseconds, and keeps user data
    off the shared-memory transport, whose channel set-up stalled the lab's publishers
    for ~0.33 s when a participant joined (config/fastdds_discovery.xml).  A user's own
    profile file wins.  Returns ``env``.
    """
    if any(env.get(name) for name in PROFILE_VARIABLES):
        return env
    path = discovery_profile_path()
    if path is not None:
        for name in PROFILE_VARIABLES:
            env[name] = path
    return env


def use_discovery_profile():
    """Apply :func:`with_discovery_profile` to this process (before its first rclpy.init)."""
    with_discovery_profile(os.environ)


def ros_environment(domain_id, base=None):
    """Return an environment for ROS processes isolated in ``domain_id`` on this host.

    It also carries the lab's Fast DDS discovery profile (:func:`with_discovery_profile`).
    """
    env = with_discovery_profile(dict(os.environ if base is None else base))
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    return env


def write_profile_without_udp_locator(path, source=None):
    """Write the lab profile (or ``source``) without its defaultUnicastLocatorList to ``path``.

    That is Fast DDS's own data path, which under LOCALHOST includes the shared-memory
    transport: for comparisons (bench/bench_join_stall.py) and the test that shows why the
    locator is there.  Returns ``path``.
    """
    import xml.etree.ElementTree as ElementTree
    namespace = 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profile'
    ElementTree.register_namespace('', namespace)
    tree = ElementTree.parse(source or discovery_profile_path())
    for rtps in tree.getroot().iter('{%s}rtps' % namespace):
        for element in rtps.findall('{%s}defaultUnicastLocatorList' % namespace):
            rtps.remove(element)
    tree.write(path, xml_declaration=True, encoding='UTF-8')
    return path
