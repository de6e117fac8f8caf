"""Peer process for the interface round-trip test.

Echoes every custom message type from ``roundtrip/in/<Type>`` to
``roundtrip/out/<Type>`` and serves a tiny ``SoftLand`` action server on
``soft_land`` (one feedback, then a result derived from the goal).
"""

import crane_msgs.action
import crane_msgs.msg
import rclpy
from rclpy.action import ActionServer
from rclpy.node import Node

MESSAGE_TYPES = ['AdcFrame', 'DigitalInputs', 'WinchFeedback', 'ActuatorCurrents',
                 'WinchCommand', 'EstimatorState', 'JointReference', 'ControllerStatus',
                 'WinchStatus']


class InterfacePeer(Node):
    """Echo node + SoftLand action server."""

    def __init__(self):
        super().__init__('interface_peer')
        self._pubs = {}
        for name in MESSAGE_TYPES:
            msg_type = getattr(crane_msgs.msg, name)
            pub = self.create_publisher(msg_type, 'roundtrip/out/' + name, 10)
            self._pubs[name] = pub
            self.create_subscription(msg_type, 'roundtrip/in/' + name, pub.publish, 10)
        self._server = ActionServer(self, crane_msgs.action.SoftLand, 'soft_land', self._execute)

    def _execute(self, goal_handle):
        goal = goal_handle.request
        feedback = crane_msgs.action.SoftLand.Feedback()
        feedback.path_parameter = goal.distance / 2.0
        feedback.voltage = -goal.max_speed
        goal_handle.publish_feedback(feedback)
        goal_handle.succeed()
        result = crane_msgs.action.SoftLand.Result()
        result.success = True
        result.distance_lowered = goal.distance
        result.touchdown_speed = goal.max_speed / 10.0
        result.message = 'peer landed %.3f m' % goal.distance
        return result


def main():
    rclpy.init()
    node = InterfacePeer()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
