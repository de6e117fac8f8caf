"""The project's QoS profiles (DESIGN.md) for node publishers and subscriptions.

rclpy is imported inside the functions, so importing this module costs nothing until a
node uses it.
"""


#: Project-wide QoS (DESIGN.md).  Sensor streams are RELIABLE, depth 5, so that
#: lockstep simulation never loses a sample; a BEST_EFFORT subscriber (rqt,
#: PlotJuggler with sensor-data QoS) still matches a RELIABLE publisher.
SENSOR_DEPTH = 5


def sensor_qos():
    """Return the QoS of the sensor / io streams (RELIABLE, KEEP_LAST 5, VOLATILE)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=SENSOR_DEPTH, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def command_qos():
    """Return the QoS of command topics (RELIABLE, KEEP_LAST 1)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def command_publisher_qos():
    """Return the QoS of command *publishers*: :func:`publisher_qos`.

    Subscribers keep ``command_qos()`` (depth 1: the newest command counts).  A writer
    history of 1 dropped commands that a slower reader - a recorder - had not yet
    acknowledged, so recordings had holes.
    """
    return publisher_qos()


#: Writer history of every stream and command publisher: a slow reader (a recorder in
#: a fast lockstep run) must not lose samples the writer already dropped.
PUBLISHER_DEPTH = 50


def publisher_qos():
    """Return the QoS of stream / command *publishers* (RELIABLE, KEEP_LAST 50).

    Compatible with every subscriber profile here; subscribers keep their own depth
    (5 for streams, 1 for commands).
    """
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=PUBLISHER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def latched_qos():
    """Return the QoS of latched state such as ``estop`` (RELIABLE, TRANSIENT_LOCAL, 1)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def estop_subscription_qos():
    """Return the QoS profiles of :func:`subscribe_estop`'s subscriptions (depth 1 each).

    DDS matches a reader only with writers that offer at least what it asks: a
    TRANSIENT_LOCAL reader only TRANSIENT_LOCAL writers, a RELIABLE reader only RELIABLE
    writers.  So:

    * RELIABLE, TRANSIENT_LOCAL: the project's latched writers (teleop, the scenario
      runner, the fault lab); a node started later gets their last value;
    * RELIABLE, VOLATILE: every RELIABLE writer, e.g. ``ros2 topic pub`` (VOLATILE);
    * BEST_EFFORT, VOLATILE: every writer, BEST_EFFORT ones included.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return [QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
                       durability=durability)
            for reliability, durability in (
                (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
                (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
                (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE))]
