"""The lab's node graph without its computation: the middleware floor of the real-time lab.

One process per node, with the node's name and namespace, its per-period topics (names,
types, QoS, reader / writer sides as the real node has them) and its timers, and callbacks
that do nothing but pass the sample's stamp on: each skeleton publishes a message
serialized once at start-up, with the stamp of the sample that triggered it patched into
its first eight bytes after the encapsulation header (``header.stamp`` is the first field
of every message here).  The executor loop is the nodes' own
(:func:`crane_common.node_run.run_node`: EventsExecutor, ``spin_once(0.1)``), the
environment and Fast DDS profile the lab's (``crane_bringup.launcher.Lab``).

What runs per 10 ms period (the real-time lab of ``bench_latency_cpu.py``):

* plant: a 100 Hz timer publishes ``io/adc``, ``io/digital`` and ``io/winch``, stamped
  with the system clock at the tick (the lab's plant stamps the ideal tick time, so its
  latency from the stamp also holds the timer's lateness); it reads
  ``io/actuator_currents``, ``io/winch_command`` and ``estop``.
* sensor_driver: on ``io/adc``, ``imu/lower_arm`` then ``imu/upper_arm``.
* estimator: reads the three ``imu/*``; on ``imu/upper_arm``, ``joint_states``; a 20 Hz
  watchdog timer.
* position_controller: on ``joint_states``, ``io/actuator_currents``; reads
  ``position_controller/reference``, ``io/digital``, ``io/winch``, ``estop``; a 20 Hz
  watchdog timer.
* winch_controller: on ``io/winch``, ``io/winch_command``; reads
  ``winch/speed_reference``, ``estop``; a 20 Hz watchdog timer.

Left out (so the skeleton's figures are a lower bound for the lab's): parameter
handling beyond rclpy's own services, the 1 Hz ``/diagnostics``, the streams that the
real nodes publish only while someone reads them (``sim/*``, ``*/status``,
``estimator/state``), and the action server.

Usage: ``bench_latency_cpu.py --configurations skeleton`` starts these (``python
bench/graph_skeleton.py NODE --ros-args -r __node:=NODE -r __ns:=/crane``).
"""

import os
import struct
import sys
import time

#: encapsulation header (4 bytes), then header.stamp (int32 sec, uint32 nanosec)
STAMP = slice(4, 12)
WATCHDOG_PERIOD_S = 0.05


_STAMP_STRUCT = struct.Struct('<iI')


def pack_stamp(sec, nanosec):
    """Return the CDR bytes (little endian) of a ``builtin_interfaces/Time``."""
    return _STAMP_STRUCT.pack(sec, nanosec)


def with_stamp(data, stamp):
    """Return serialized ``data`` (``header`` first) with the stamp bytes ``stamp``."""
    return data[:STAMP.start] + stamp + data[STAMP.stop:]


def sample_templates():
    """Return {topic: (message type, serialized bytes)} of every message a skeleton sends.

    The io/* samples are the lab plant's own at its start state (its ADC channels, stop
    sensors and winch feedback), so the skeleton sends what the lab sends, byte for byte
    in size.
    """
    import array

    from crane_description.crane_model import JOINT_NAMES
    from crane_description.parameters import load_parameters
    from crane_msgs.msg import ActuatorCurrents, AdcFrame, DigitalInputs, WinchCommand, \
        WinchFeedback
    from crane_sim.plant import Plant
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu, JointState

    plant = Plant(load_parameters('lab'), load_mass_kg=6.0)
    channels, counts = plant.sample_io()
    names, states = plant.digital_inputs()
    joints = list(JOINT_NAMES)
    messages = {
        'io/adc': AdcFrame(channels=list(channels), counts=array.array('h', counts)),
        'io/digital': DigitalInputs(channels=names, state=states),
        'io/winch': WinchFeedback(**plant.winch_feedback()),
        'imu/lower_arm': Imu(),
        'imu/upper_arm': Imu(),
        'joint_states': JointState(name=joints, position=[0.0, 0.78, -0.78],
                                   velocity=[0.0, 0.01, -0.01]),
        'io/actuator_currents': ActuatorCurrents(joints=joints, current=[0.0, 1.5, -0.7]),
        'io/winch_command': WinchCommand(mode=1, voltage=2.0),
    }
    for topic in ('imu/lower_arm', 'imu/upper_arm'):
        messages[topic].header.frame_id = topic.replace('imu/', '') + '_imu'
        messages[topic].orientation_covariance[0] = -1.0
    return {topic: (type(msg), serialize_message(msg)) for topic, msg in messages.items()}


#: per node: (topics it publishes, its readers as (topic, QoS kind, topics published on
#: each sample of it or None), its timers [s] that do nothing (watchdogs)); the plant's
#: 100 Hz timer that publishes its topics is added in :func:`skeleton_node`
GRAPH = {
    'plant': (('io/adc', 'io/digital', 'io/winch'),
              (('io/actuator_currents', 'command', None), ('io/winch_command', 'command', None),
               ('estop', 'latched', None)), ()),
    'sensor_driver': (('imu/lower_arm', 'imu/upper_arm'),
                      (('io/adc', 'sensor', ('imu/lower_arm', 'imu/upper_arm')),), ()),
    'estimator': (('joint_states',),
                  (('imu/lower_arm', 'sensor', None),
                   ('imu/upper_arm', 'sensor', ('joint_states',)),
                   ('imu/base', 'sensor', None)), (WATCHDOG_PERIOD_S,)),
    'position_controller': (('io/actuator_currents',),
                            (('joint_states', 'sensor', ('io/actuator_currents',)),
                             ('position_controller/reference', 'command', None),
                             ('io/digital', 'sensor', None), ('io/winch', 'sensor', None),
                             ('estop', 'latched', None)), (WATCHDOG_PERIOD_S,)),
    'winch_controller': (('io/winch_command',),
                         (('io/winch', 'sensor', ('io/winch_command',)),
                          ('winch/speed_reference', 'command', None), ('estop', 'latched', None)),
                         (WATCHDOG_PERIOD_S,)),
}

NODES = tuple(GRAPH)


def _reader_types():
    """Return {topic: message type} of the topics read but never sent by a skeleton."""
    from crane_msgs.msg import JointReference
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Bool, Float64
    return {'estop': Bool, 'imu/base': Imu, 'position_controller/reference': JointReference,
            'winch/speed_reference': Float64}


def skeleton_node(name):
    """Return the skeleton rclpy node of lab node ``name`` (one of :data:`NODES`)."""
    from crane_common.qos import command_qos, latched_qos, publisher_qos, sensor_qos
    from rclpy.node import Node

    if name not in GRAPH:
        raise ValueError('no skeleton for node %r (one of %s)' % (name, ', '.join(NODES)))
    publishes, reads, timers = GRAPH[name]
    templates = sample_templates()
    types = dict(_reader_types(), **{topic: t for topic, (t, _) in templates.items()})
    qos = {'sensor': sensor_qos, 'command': command_qos, 'latched': latched_qos}
    node = Node(name)
    publishers = {}
    for topic in publishes:
        publishers[topic] = (node.create_publisher(types[topic], topic, publisher_qos()),
                             templates[topic][1])

    def send(topics, stamp):
        for topic in topics:
            pub, data = publishers[topic]
            pub.publish(with_stamp(data, stamp))

    def relay(outputs):
        return lambda data: send(outputs, bytes(data[STAMP]))

    for topic, kind, outputs in reads:
        node.create_subscription(types[topic], topic,
                                 relay(outputs) if outputs else (lambda data: None),
                                 qos[kind](), raw=True)
    for period in timers:
        node.create_timer(period, lambda: None)
    if name == 'plant':
        def tick():
            send(publishes, pack_stamp(*divmod(time.time_ns(), 1000000000)))
        node.create_timer(0.01, tick)
    node.get_logger().info('skeleton %s up' % name)
    return node


def skeleton_lab(graph, env, log_dir):
    """Return the lab's processes with this script in place of every node's code.

    A :class:`crane_bringup.launcher.Lab` of ``graph`` (same environment, Fast DDS
    profile, process groups, start order and stop; teleop left out) whose node commands
    run the node's skeleton, node logs in ``log_dir/nodes.log``.  Not started.
    """
    from crane_bringup.launcher import Lab
    script = os.path.abspath(__file__)

    class SkeletonLab(Lab):
        def command(self, node):
            return [sys.executable, script, node.name, '--ros-args', '-r',
                    '__node:=' + node.name, '-r', '__ns:=' + graph.namespace]

    return SkeletonLab(graph, preset='lab', lockstep=False, env=env, output=None,
                       log_path=os.path.join(log_dir, 'nodes.log'), skip=('teleop',))


def main(argv=None):
    """Run the skeleton of the node named by the first argument."""
    from crane_common.node_run import run_node
    argv = list(sys.argv if argv is None else argv)
    if len(argv) < 2 or argv[1] not in NODES:
        sys.stderr.write('usage: graph_skeleton.py NODE [--ros-args ...]; NODE one of %s\n'
                         % ', '.join(NODES))
        return 2
    name = argv[1]
    run_node(lambda: skeleton_node(name), args=argv)
    return 0


if __name__ == '__main__':
    sys.exit(main())
