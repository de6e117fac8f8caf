"""Record ROS 2 topics into MCAP files that rosbag2, PlotJuggler and Foxglove read.

``crane record`` and ``python -m crane_bringup.recording``: the :class:`Recorder` on the
running lab's graph until Ctrl-C.
"""

import argparse
import datetime
import os
import sys

from crane_bringup import arguments
from crane_bringup.recording.recorder import DEFAULT_EXCLUDE, Recorder


def default_output_path():
    """Return ``crane_YYYYmmdd_HHMMSS`` (a rosbag2 folder name in the current directory)."""
    return datetime.datetime.now().strftime('crane_%Y%m%d_%H%M%S')


def add_arguments(parser):
    """Add the ``crane record`` arguments to an argparse (sub)parser."""
    parser.add_argument('topics', nargs='*',
                        help='topics to record (default: every topic, discovered as it appears)')
    parser.add_argument('-o', '--output',
                        help='output: NAME.mcap = one MCAP file, else a rosbag2 folder '
                             '(default crane_<date>_<time>)')
    parser.add_argument('--namespace', help='discover only topics under this namespace, '
                        'e.g. /crane')
    parser.add_argument('--exclude', action='append', default=None, metavar='REGEX',
                        help='leave out discovered topics matching REGEX (repeatable; '
                             'default: /rosout, /parameter_events, hidden topics)')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='log times from /clock (the lab in lockstep)')
    parser.add_argument('--duration', type=arguments.positive_float,
                        help='stop after this many seconds (wall clock); default: until '
                             'Ctrl-C')
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd',
                        help='MCAP chunk compression (default zstd)')
    parser.set_defaults(func=run)


def run(args):
    """Run ``crane record``: record until Ctrl-C / SIGTERM / --duration, then print counts."""
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException
    if args.duration is not None and not args.duration > 0:
        print('crane record: --duration must be > 0', file=sys.stderr)
        return 2
    output = args.output or default_output_path()
    from crane_bringup.domains import use_lab_transport
    use_lab_transport()  # the lab's Fast DDS settings (UDP only), as the nodes
    rclpy.init(args=[])  # our argv is not for rcl (it would read FROM:=TO as a remap)
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    recorder = None
    try:
        recorder = Recorder(output, topics=args.topics or None, namespace=args.namespace,
                            exclude=DEFAULT_EXCLUDE if args.exclude is None else args.exclude,
                            use_sim_time=args.use_sim_time, compression=args.compression,
                            logger=lambda text: print('[crane record] ' + text, flush=True))
        print('[crane record] writing %s (Ctrl-C stops)' % output, flush=True)
        from rclpy.clock import Clock, ClockType
        reported = [-1]

        def progress():
            if recorder.writer.message_count != reported[0]:
                reported[0] = recorder.writer.message_count
                print('[crane record] recorded %d messages on %d topics' % (
                    reported[0], len(recorder.subscribed_topics)), flush=True)

        recorder.node.create_timer(1.0, progress, clock=Clock(clock_type=ClockType.STEADY_TIME))
        recorder.spin(args.duration)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print('crane record: %s' % error, file=sys.stderr)
        return 2
    finally:
        if recorder is not None:
            recorder.close()
            for topic, count in sorted(recorder.counts.items()):
                print('[crane record] %6d  %s' % (count, topic), flush=True)
            print('[crane record] %d messages in %s' % (recorder.writer.message_count,
                                                        recorder.path), flush=True)
            if not recorder.subscribed_topics:
                print('[crane record] no topic matched: is the lab running, in this '
                      'ROS_DOMAIN_ID (%s) and with the lab\'s Fast DDS profile?  '
                      '(`crane up` in a shell with the same env.sh)'
                      % os.environ.get('ROS_DOMAIN_ID', '0'), flush=True)
        rclpy.try_shutdown()
    return 0


def main(argv=None):
    """``python -m crane_bringup.recording``: same as ``crane record``."""
    parser = argparse.ArgumentParser(prog='crane record', description=__doc__.split('\n')[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))
