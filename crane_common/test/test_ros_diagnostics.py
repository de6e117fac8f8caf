"""NodeDiagnostics publishes counters and status on /diagnostics."""

from crane_bringup.testing import DomainLease
from crane_common.ros_diagnostics import NodeDiagnostics, WARN
from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.executors import SingleThreadedExecutor


def test_rejections_and_status_reach_diagnostics():
    lease = DomainLease()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    node = rclpy.create_node('diag_under_test', context=context)
    listener = rclpy.create_node('diag_listener', context=context)
    received = []
    listener.create_subscription(DiagnosticArray, '/diagnostics', received.append, 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(listener)
    try:
        diagnostics = NodeDiagnostics(node, period=0.05)
        assert diagnostics.reject('io/adc', 'NaN in counts') == 1
        assert diagnostics.reject('io/adc', 'wrong length') == 2
        # one log line per key and throttle period; other keys have their own
        assert diagnostics.warn_throttled('x', 'first', 60.0)
        assert not diagnostics.warn_throttled('x', 'again', 60.0)
        assert diagnostics.warn_throttled('y', 'other key', 60.0)
        diagnostics.set_status(WARN, 'sensor stale')
        for _ in range(200):
            executor.spin_once(timeout_sec=0.02)
            if any(a.status[0].message == 'sensor stale' for a in received):
                break
        status = [a.status[0] for a in received if a.status[0].message == 'sensor stale'][-1]
        assert status.name == '/diag_under_test'
        assert status.level == bytes([WARN])
        assert {kv.key: kv.value for kv in status.values}['rejected_io_adc'] == '2'
    finally:
        executor.shutdown()
        node.destroy_node()
        listener.destroy_node()
        rclpy.shutdown(context=context)
        lease.release()
