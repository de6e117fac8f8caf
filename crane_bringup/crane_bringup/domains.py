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


def discovery_profile_path():
    """Return config/fastdds_discovery.xml (the lab's profile under SUBNET) or None.

    The node processes do not read it: they generate the same profile
    (:func:`crane_common.dds_transport.profile_xml`, a test keeps the two equal).  It
    is there for a user's own Fast DDS tools on the lab network.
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


def lab_child_environment(env):
    """Return a copy of ``env`` for a lab node process: the user's own, as in a shell.

    What this process applied to itself (:func:`use_lab_transport`) is undone, so each
    node process takes the lab's Fast DDS settings itself at start-up
    (``crane_common.dds_transport``; a profile file of the user's wins).
    """
    from crane_common.dds_transport import user_environment
    return user_environment(env)


def use_lab_transport():
    """Give this process's participant the lab's Fast DDS settings (before rclpy.init)."""
    from crane_common.dds_transport import apply_lab_transport
    apply_lab_transport()


def ros_environment(domain_id, base=None):
    """Return an environment for ROS processes isolated in ``domain_id`` on this host.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and no static peers; the node processes
    take the lab's Fast DDS settings themselves (:func:`lab_child_environment`).
    """
    env = lab_child_environment(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    return env


#: What a process needs to start Python with this workspace's rclpy; nothing of ROS or DDS.
_BARE_VARIABLES = ('PATH', 'HOME', 'LANG', 'PYTHONPATH', 'LD_LIBRARY_PATH', 'AMENT_PREFIX_PATH',
                   'VIRTUAL_ENV', 'TMPDIR')


def bare_environment(domain_id, base=None):
    """Return the environment of a participant that joins with no settings in ``domain_id``.

    Only ``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and what starting
    Python needs: what ``ros2 topic echo`` in a plain shell on the lab's host has.
    """
    base = lab_child_environment(os.environ if base is None else base)
    env = {name: base[name] for name in _BARE_VARIABLES if name in base}
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


#: A participant that joins as ``ros2 topic echo`` / ``ros2 param get`` do: it subscribes
#: to ``io/actuator_currents`` and ``joint_states``, asks the position controller for a
#: parameter, prints ``joined`` once it has both, and spins until argv[2] seconds are over.
BARE_JOINER = '''
import sys, time
import rclpy
from crane_msgs.msg import ActuatorCurrents
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import JointState
namespace = sys.argv[1]
rclpy.init()
node = rclpy.create_node('bare_joiner')
received = [0]
def count(msg):
    received[0] += 1
node.create_subscription(ActuatorCurrents, namespace + '/io/actuator_currents', count, 10)
node.create_subscription(JointState, namespace + '/joint_states', count, 10)
client = node.create_client(GetParameters, namespace + '/position_controller/get_parameters')
future = None
reported = False
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    if future is None and client.service_is_ready():
        future = client.call_async(GetParameters.Request(names=['state_timeout']))
    rclpy.spin_once(node, timeout_sec=0.05)
    if not reported and received[0] > 0 and future is not None and future.done():
        print('joined', flush=True)
        reported = True
node.destroy_node()
rclpy.shutdown()
'''


def start_bare_joiner(domain_id, namespace, seconds):
    """Start :data:`BARE_JOINER` in :func:`bare_environment`, its own process group.

    Returns the Popen (stdout a text pipe: ``joined`` once it has data and an answer).
    """
    import subprocess
    import sys
    return subprocess.Popen([sys.executable, '-c', BARE_JOINER, namespace.rstrip('/'),
                             str(float(seconds))], env=bare_environment(domain_id),
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            start_new_session=True)
