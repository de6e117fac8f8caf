"""The lab's node graph without its computation: the middleware floor of the real-time lab.

One process per node, with the node's name and namespace, its per-period topics (names,
types, QoS, reader / writer sides as the real node has them) and its timers, and callbacks
that do nothing but pass the sample's stamp on: each skeleton publishes a message
serialized once at start-up, with the stamp of the sample that triggered it patched into
its first eight bytes after the encapsulation header (``header.stamp`` is the first field
of every message here).  The executor loop is the nodes' own
(:func:`crane_description.ros_params.run_node`: EventsExecutor, ``spin_once(0.1)``), the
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

import sys
import time

NODES = ('plant', 'winch_controller', 'sensor_driver', 'estimator', 'position_controller')
#: encapsulation header (4 bytes), then header.stamp (int32 sec, uint32 nanosec)
STAMP = slice(4, 12)
WATCHDOG_PERIOD_S = 0.05


def _templates():
    """Return {topic: (message type, serialized bytes)} of every message a skeleton sends."""
    import array

    from crane_msgs.msg import ActuatorCurrents, AdcFrame, DigitalInputs, WinchCommand, \
        WinchFeedback
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu, JointState

    joints = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']
    adc = AdcFrame(channels=['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm',
                             'accel_upper_arm'], counts=array.array('h', [1200, -800, 300, 20]))
    digital = DigitalInputs(channels=['%s/%s_stop' % (j, end) for j in joints
                                      for end in ('lower', 'upper')], state=[False] * 6)
    messages = {
        'io/adc': adc,
        'io/digital': digital,
        'io/winch': WinchFeedback(wire_on_reel=1.2, wire_speed=0.01, motor_current=0.5),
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


def skeleton_node(name):
    """Return the skeleton rclpy node of lab node ``name`` (one of :data:`NODES`)."""
    from crane_description.ros_params import command_qos, latched_qos, publisher_qos, \
        sensor_qos
    from crane_msgs.msg import JointReference
    from rclpy.node import Node
    from std_msgs.msg import Bool, Float64

    templates = _templates()
    node = Node(name)
    publishers = {}

    def publisher(topic):
        msg_type, data = templates[topic]
        pub = node.create_publisher(msg_type, topic, publisher_qos())
        publishers[topic] = (pub, data[:STAMP.start], data[STAMP.stop:])
        return pub

    def send(topic, stamp):
        pub, head, tail = publishers[topic]
        pub.publish(head + stamp + tail)

    def relay(outputs):
        def on_sample(data):
            stamp = bytes(data[STAMP])
            for topic in outputs:
                send(topic, stamp)
        return on_sample

    def read(msg_type, topic, qos, callback=None):
        node.create_subscription(msg_type, topic, callback or (lambda data: None), qos,
                                 raw=True)

    def read_template(topic, qos, callback=None):
        read(templates[topic][0], topic, qos, callback)

    def watchdog():
        node.create_timer(WATCHDOG_PERIOD_S, lambda: None)

    from sensor_msgs.msg import Imu
    if name == 'plant':
        for topic in ('io/adc', 'io/digital', 'io/winch'):
            publisher(topic)
        read_template('io/actuator_currents', command_qos())
        read_template('io/winch_command', command_qos())
        read(Bool, 'estop', latched_qos())
        import struct
        pack = struct.Struct('<iI').pack

        def tick():
            sec, nanosec = divmod(time.time_ns(), 1000000000)
            stamp = pack(sec, nanosec)
            for topic in ('io/adc', 'io/digital', 'io/winch'):
                send(topic, stamp)
        node.create_timer(0.01, tick)
    elif name == 'sensor_driver':
        publisher('imu/lower_arm')
        publisher('imu/upper_arm')
        read_template('io/adc', sensor_qos(), relay(('imu/lower_arm', 'imu/upper_arm')))
    elif name == 'estimator':
        publisher('joint_states')
        read_template('imu/lower_arm', sensor_qos())
        read_template('imu/upper_arm', sensor_qos(), relay(('joint_states',)))
        read(Imu, 'imu/base', sensor_qos())
        watchdog()
    elif name == 'position_controller':
        publisher('io/actuator_currents')
        read_template('joint_states', sensor_qos(), relay(('io/actuator_currents',)))
        read(JointReference, 'position_controller/reference', command_qos())
        read_template('io/digital', sensor_qos())
        read_template('io/winch', sensor_qos())
        read(Bool, 'estop', latched_qos())
        watchdog()
    elif name == 'winch_controller':
        publisher('io/winch_command')
        read_template('io/winch', sensor_qos(), relay(('io/winch_command',)))
        read(Float64, 'winch/speed_reference', command_qos())
        read(Bool, 'estop', latched_qos())
        watchdog()
    else:
        raise ValueError('no skeleton for node %r (one of %s)' % (name, ', '.join(NODES)))
    node.get_logger().info('skeleton %s up' % name)
    return node


def main(argv=None):
    """Run the skeleton of the node named by the first argument."""
    from crane_description.ros_params import run_node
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
