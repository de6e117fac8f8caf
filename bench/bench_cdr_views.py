"""Benchmark the CDR views of the lab's per-period messages against rclpy's deserialization.

``crane_common.cdr_views`` decodes the serialized bytes of the messages every node
receives each control period (what rmw_fastrtps hands a ``raw=True`` subscription) into
light views; rclpy's ``deserialize_message`` builds the full message objects.  The
hand-written decoders stay only if they pay: this prints microseconds per message for
both, min and median over interleaved rounds, and their ratio per message type (no
target; test_cdr_views.py keeps the views equal to rclpy's messages field by field).

Usage: python bench/bench_cdr_views.py [--number N] [--repeat R] [--json PATH]
"""

import argparse
import os
import statistics
import sys
import timeit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_json_argument, figure  # noqa: E402


def messages():
    """Return ``[(type name, message)]``: one typical message of each per-period type."""
    from crane_msgs.msg import ActuatorCurrents, AdcFrame, DigitalInputs, WinchFeedback
    from sensor_msgs.msg import Imu, JointState
    joints = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']
    state = JointState(name=joints, position=[0.1, 0.7, -0.6], velocity=[0.0, 0.01, -0.02])
    imu = Imu()
    imu.header.frame_id = 'lower_arm_imu'
    imu.angular_velocity.y = -0.02
    imu.linear_acceleration.x = 6.9
    adc = AdcFrame(channels=['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm',
                             'accel_upper_arm'], counts=[8192, 8200, 4915, 4000])
    digital = DigitalInputs(names=['%s/%s_stop' % (j, end) for j in joints[1:]
                                   for end in ('lower', 'upper')], states=[False] * 4)
    currents = ActuatorCurrents(joints=joints, current=[0.0, 1.2, 0.4])
    winch = WinchFeedback(wire_on_reel=99.5, wire_speed=0.0)
    return [('sensor_msgs/JointState', state), ('sensor_msgs/Imu', imu),
            ('crane_msgs/AdcFrame', adc), ('crane_msgs/DigitalInputs', digital),
            ('crane_msgs/ActuatorCurrents', currents), ('crane_msgs/WinchFeedback', winch)]


def measure(number, repeat):
    """Return ``{type name: (view us, rclpy us)}``, each the min over interleaved rounds."""
    from crane_common.cdr_views import decoder_for
    from rclpy.serialization import deserialize_message, serialize_message
    cases = []
    for name, msg in messages():
        data = serialize_message(msg)
        decode = decoder_for(type(msg))
        cases.append((name, lambda d=data, f=decode: f(d),
                      lambda d=data, t=type(msg): deserialize_message(d, t)))
    times = {name: ([], []) for name, _, _ in cases}
    for _ in range(repeat):
        for name, view, full in cases:
            for out, func in zip(times[name], (view, full)):
                out.append(timeit.timeit(func, number=number) / number * 1e6)
    result = {}
    for name, (view, full) in times.items():
        print('%-30s view min %6.2f median %6.2f us   rclpy min %6.2f median %6.2f us'
              % (name, min(view), statistics.median(view), min(full),
                 statistics.median(full)))
        result[name] = (min(view), min(full))
    return result


def main(argv=None):
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--number', type=int, default=5000, help='calls per round')
    parser.add_argument('--repeat', type=int, default=5, help='interleaved rounds')
    add_json_argument(parser)
    args = parser.parse_args(argv)
    for name, (view, full) in measure(args.number, args.repeat).items():
        key = name.split('/')[1].lower()
        figure('cdr_view_%s' % key, 'CDR view of %s' % name, view, 'us',
               detail='rclpy deserialize_message %.2f us: %.1fx the view' % (full, full / view),
               json_path=args.json)


if __name__ == '__main__':
    main()
