"""The Fast DDS settings every lab process applies to itself before ``rclpy.init``.

ROS-free (environment and XML only).  :func:`apply_lab_transport` is called by
``node_run.run_node`` (every node executable), the composed lab's container and the
tools that own a participant (the test harness, ``crane scenario``, the benches), so the
lab takes its transport settings however it is started (``ros2 launch``, ``ros2 run``,
``crane up``), without anything exported in the user's shell.

What it sets (:func:`profile_xml`, :func:`lab_transport_changes`):

* **UDPv4 only, no shared memory.**  A participant that joins with Fast DDS's defaults
  (``ros2 topic echo``, any bare rclpy process) announces a shared-memory locator for each
  of its readers.  A lab writer that has the shared-memory transport opens a channel to
  that port on the first send, and every ``publish()`` of that participant waits for it
  (``RTPSWriter::send_nts``, the participant's send-resources mutex): ~0.33 s in about
  a third of the joins, longer than the position controller's ``state_timeout``.  A
  participant without that transport skips the shared-memory locator and sends to the
  joiner's UDP locator, so a join costs the lab nothing (``bench/bench_join_stall.py``,
  ``crane_bringup/test/test_bare_joins.py``).
* **Discovery timing**: 40 initial announcements 100 ms apart, then one every 0.5 s
  (Fast DDS: 5, then 3 s), so nodes started a second apart match in tens of ms.
* **The user's discovery range.**  Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
  rmw_fastrtps (8.4, Fast DDS 2.14) replaces the transports of any profile by its own
  shared-memory + UDPv4 pair.  So under LOCALHOST the process sets the range to SUBNET
  for itself, for which rmw_fastrtps keeps the profile's transports, and the profile
  carries what LOCALHOST means to rmw_fastrtps: no multicast, a metatraffic unicast
  locator, initial peers 127.0.0.1 (participants 0-31, ``maxInitialPeersRange``) and
  the ``ROS_STATIC_PEERS``.  Under SUBNET (the default) or OFF only the transport and
  the timing change; multicast discovery, the interfaces and ``ROS_STATIC_PEERS`` are
  rmw_fastrtps's, so nodes on different hosts talk.

A profile file named in the environment (``FASTRTPS_DEFAULT_PROFILES_FILE`` /
``FASTDDS_DEFAULT_PROFILES_FILE``) is the user's choice and wins: nothing is changed.
The process records what it changed (``CRANE_DDS_ORIGINAL``), and
:func:`user_environment` gives a child process the user's environment back, so the
child applies the settings afresh.
"""

import hashlib
import json
import os
import socket
import tempfile

#: Environment variables naming a Fast DDS XML profile file (2.x reads the first, 3.x the
#: second).
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
#: JSON of the variables :func:`apply_lab_transport` changed: name -> the user's value
#: (None: unset).
ORIGINAL_VARIABLE = 'CRANE_DDS_ORIGINAL'
RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PEERS_VARIABLE = 'ROS_STATIC_PEERS'
LOCALHOST_ONLY_VARIABLE = 'ROS_LOCALHOST_ONLY'
#: Participants per host reached through the 127.0.0.1 initial peer (rmw_fastrtps's
#: LOCALHOST value).
MAX_INITIAL_PEERS_RANGE = 32
#: Discovery timing: initial announcements (count, period [s]) and the lease
#: announcement period [s].
INITIAL_ANNOUNCEMENTS = (40, 0.1)
LEASE_ANNOUNCEMENT_S = 0.5
NAMESPACE = 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profile'


def discovery_range(env):
    """Return the discovery range rcl derives from ``env``.

    'LOCALHOST', 'SUBNET', 'OFF' or 'SYSTEM_DEFAULT': ``ROS_LOCALHOST_ONLY=1`` is LOCALHOST
    (deprecated, still honoured by rcl), an unset or empty range is SUBNET, an unknown
    value LOCALHOST (rcl: "assuming localhost only").
    """
    if env.get(LOCALHOST_ONLY_VARIABLE, '') == '1':
        return 'LOCALHOST'
    value = env.get(RANGE_VARIABLE, '').strip().upper()
    if not value:
        return 'SUBNET'
    if value in ('LOCALHOST', 'SUBNET', 'OFF', 'SYSTEM_DEFAULT'):
        return value
    return 'LOCALHOST'


def static_peers(env):
    """Return the IPv4 addresses of ``ROS_STATIC_PEERS`` (';'-separated names/addresses).

    A name is resolved as rmw_fastrtps does (first IPv4); an unresolvable one raises
    ValueError naming it.
    """
    peers = []
    for name in env.get(PEERS_VARIABLE, '').split(';'):
        name = name.strip()
        if not name:
            continue
        try:
            peers.append(socket.gethostbyname(name))
        except OSError as error:
            raise ValueError('%s: cannot resolve peer %r (%s)' % (PEERS_VARIABLE, name, error))
    return peers


def _duration(seconds):
    whole = int(seconds)
    return '<sec>%d</sec><nanosec>%d</nanosec>' % (whole, round((seconds - whole) * 1e9))


def _locator(address=None):
    inner = '<address>%s</address>' % address if address else ''
    return '<locator><udpv4>%s</udpv4></locator>' % inner


def profile_xml(localhost=False, peers=(), udp_only=True):
    """Return the lab's Fast DDS profile (XML text).

    A default participant profile with one UDPv4 user transport (no built-in transports,
    so no shared memory) and the discovery timing.  ``localhost``: also the discovery of
    rmw_fastrtps's LOCALHOST range (no multicast, initial peers 127.0.0.1 and ``peers``),
    for a process that runs with the range SUBNET.  ``udp_only=False``: the timing alone
    (Fast DDS's or rmw_fastrtps's transports; for comparisons).
    """
    count, period = INITIAL_ANNOUNCEMENTS
    builtin = [
        '<discovery_config>',
        '<initialAnnouncements><count>%d</count><period>%s</period></initialAnnouncements>'
        % (count, _duration(period)),
        '<leaseAnnouncement>%s</leaseAnnouncement>' % _duration(LEASE_ANNOUNCEMENT_S),
        '</discovery_config>']
    if localhost:
        builtin += ['<metatrafficUnicastLocatorList>%s</metatrafficUnicastLocatorList>'
                    % _locator(),
                    '<initialPeersList>%s</initialPeersList>'
                    % ''.join(_locator(a) for a in ['127.0.0.1'] + list(peers))]
    transports = [
        '  <transport_descriptors>',
        '    <transport_descriptor>',
        '      <transport_id>crane_lab_udpv4</transport_id>',
        '      <type>UDPv4</type>',
        '      <maxInitialPeersRange>%d</maxInitialPeersRange>' % MAX_INITIAL_PEERS_RANGE,
        '    </transport_descriptor>',
        '  </transport_descriptors>']
    use = ['      <userTransports><transport_id>crane_lab_udpv4</transport_id></userTransports>',
           '      <useBuiltinTransports>false</useBuiltinTransports>']
    return '\n'.join([
        '<?xml version="1.0" encoding="UTF-8" ?>',
        '<profiles xmlns="%s">' % NAMESPACE] + (transports if udp_only else []) + [
        '  <participant profile_name="crane_lab" is_default_profile="true">',
        '    <rtps>'] + (use if udp_only else []) + [
        '      <builtin>',
        ''.join('        %s\n' % line for line in builtin).rstrip('\n'),
        '      </builtin>',
        '    </rtps>',
        '  </participant>',
        '</profiles>',
        ''])


def write_profile(text, directory=None):
    """Write ``text`` to a file named by its hash (atomically); return the path."""
    directory = directory or os.path.join(tempfile.gettempdir(),
                                          'crane_lab_fastdds_%d' % os.getuid())
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, 'profile_%s.xml'
                        % hashlib.sha256(text.encode()).hexdigest()[:16])
    if not os.path.isfile(path):
        partial = '%s.%d.tmp' % (path, os.getpid())
        with open(partial, 'w') as handle:
            handle.write(text)
        os.replace(partial, path)
    return path


def user_environment(env):
    """Return a copy of ``env`` with :func:`apply_lab_transport`'s changes undone."""
    env = dict(env)
    original = env.pop(ORIGINAL_VARIABLE, None)
    if original:
        for name, value in json.loads(original).items():
            if value is None:
                env.pop(name, None)
            else:
                env[name] = value
    return env


def lab_transport_changes(env, directory=None):
    """Return the variables to set in ``env`` (name -> value; None: unset) for the lab.

    Empty when ``env`` names a profile file (the user's wins).  Writes the profile file.
    """
    env = user_environment(env)
    if any(env.get(name) for name in PROFILE_VARIABLES):
        return {}
    changes = {}
    if discovery_range(env) == 'LOCALHOST':
        text = profile_xml(localhost=True, peers=static_peers(env))
        changes.update({RANGE_VARIABLE: 'SUBNET', PEERS_VARIABLE: None,
                        LOCALHOST_ONLY_VARIABLE: None})
    else:
        text = profile_xml()
    path = write_profile(text, directory)
    changes.update({name: path for name in PROFILE_VARIABLES})
    return changes


def apply_lab_transport(env=None, directory=None):
    """Apply the lab's settings to ``env`` (default: this process's, before rclpy.init).

    Returns the profile path applied, or None when a profile of the user's is in force.
    Calling it again is harmless (the user's values are recorded once).
    """
    env = os.environ if env is None else env
    user = user_environment(env)
    changes = lab_transport_changes(user, directory)
    recorded = json.loads(env.get(ORIGINAL_VARIABLE) or '{}')
    for name in changes:
        recorded.setdefault(name, user.get(name))
    for name, value in changes.items():
        if value is None:
            env.pop(name, None)
        else:
            env[name] = value
    if recorded:
        env[ORIGINAL_VARIABLE] = json.dumps(recorded, sort_keys=True)
    return changes.get(PROFILE_VARIABLES[0])
