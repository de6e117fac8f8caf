"""The ``fault_relay`` node: a man-in-the-middle at the lab's I/O boundary (issue 9).

A test node (:mod:`crane_bringup.test_nodes`), not part of the lab graph: no launch file
and no ``crane`` command start it; the fault lab of the tests does.  Fault injection
(:mod:`crane_bringup.testing.faults`) remaps the plant's ``io/adc`` and ``io/digital``
to ``io/adc_raw`` / ``io/digital_raw``; this node forwards every frame to ``io/adc`` /
``io/digital`` and, while a fault is set, corrupts it the way a broken sensor or wire
at the PLC input would:

* ``stuck_adc`` - ADC channels stuck at a count, e.g. ``'accel_lower_arm:32767'``
  (the positive rail of the int16 +-10 V converter, DESIGN.md ``io/adc``);
* ``stuck_digital`` - digital inputs stuck at a state, e.g.
  ``'lower_arm_joint/lower_stop:false'`` (a stop sensor stuck off).

Both are runtime parameters (comma-separated ``name:value`` lists, ``''`` = no fault),
validated: bad syntax, an out-of-range count, a duplicate name, or - once frames have
been seen - a channel the frames do not carry is rejected with a reason and the old
faults stay.  The corruption logic is the ROS-free :class:`FrameCorruptor`; the node
only translates messages.  It runs in its own process with the EventsExecutor
(:func:`crane_common.node_run.run_node`), so forwarding costs well under a
millisecond and does not depend on the (busy) test process.

QoS: subscriptions ``sensor_qos()`` and publishers ``publisher_qos()``, as the plant
(crane_sim/plant_node.py) and its readers use.  Frames are forwarded with their
stamps unchanged; a frame whose channel and value arrays differ in length is
forwarded unchanged and counted as rejected (the downstream node rejects it).

Run: ``fault_relay --ros-args -r __ns:=/crane`` (console script) or
``python -m crane_bringup.test_nodes.fault_relay``.
"""

ADC_MIN_COUNTS = -32768
"""Smallest int16 ADC count (DESIGN.md ``io/adc``: int16, +-10 V full scale) [counts]."""
ADC_MAX_COUNTS = 32767
"""Largest int16 ADC count (the positive rail) [counts]."""

_TRUE = ('true', '1', 'on')
_FALSE = ('false', '0', 'off')


def _split_items(text, kind):
    """Return [(name, value_text)] of a ``name:value,name:value`` list ('' = none)."""
    if not isinstance(text, str):
        raise ValueError('%s must be a string, got %r' % (kind, text))
    items = []
    if not text.strip():
        return items
    for raw in text.split(','):
        item = raw.strip()
        if not item:
            raise ValueError('%s %r has an empty entry' % (kind, text))
        name, sep, value = item.rpartition(':')
        name = name.strip()
        value = value.strip()
        if not sep or not name or not value:
            raise ValueError('%s entry %r is not name:value' % (kind, item))
        if any(c.isspace() for c in name):
            raise ValueError('%s channel name %r contains white space' % (kind, name))
        if name in [n for n, _ in items]:
            raise ValueError('%s names channel %r twice' % (kind, name))
        items.append((name, value))
    return items


def parse_stuck_adc(text):
    """Return {channel: counts} of a ``stuck_adc`` text; ValueError with the reason.

    ``'accel_lower_arm:32767, gyro_upper_arm:-32768'`` -> two stuck channels; counts
    are integers in [-32768, 32767].
    """
    stuck = {}
    for name, value in _split_items(text, 'stuck_adc'):
        try:
            counts = int(value, 10)
        except ValueError:
            raise ValueError('stuck_adc value %r of %s is not an integer count'
                             % (value, name)) from None
        if not ADC_MIN_COUNTS <= counts <= ADC_MAX_COUNTS:
            raise ValueError('stuck_adc value %d of %s is outside the int16 range [%d, %d]'
                             % (counts, name, ADC_MIN_COUNTS, ADC_MAX_COUNTS))
        stuck[name] = counts
    return stuck


def parse_stuck_digital(text):
    """Return {input: state} of a ``stuck_digital`` text; ValueError with the reason.

    ``'lower_arm_joint/lower_stop:false'`` -> one input stuck off; states are
    true/false (also 1/0, on/off), case-insensitive.
    """
    stuck = {}
    for name, value in _split_items(text, 'stuck_digital'):
        word = value.lower()
        if word in _TRUE:
            stuck[name] = True
        elif word in _FALSE:
            stuck[name] = False
        else:
            raise ValueError('stuck_digital value %r of %s is not true/false' % (value, name))
    return stuck


def format_stuck(stuck):
    """Return the parameter text of a {name: value} fault dict (inverse of the parsers)."""
    def text(value):
        if isinstance(value, bool):
            return 'true' if value else 'false'
        return '%d' % value
    return ','.join('%s:%s' % (name, text(value)) for name, value in stuck.items())


class FrameCorruptor:
    """ROS-free fault state of the relay: which channels are stuck at what.

    Frames are (channel names, values) pairs; :meth:`adc` / :meth:`digital` return the
    values to forward (the same list object when nothing is stuck in that frame) and
    count forwarded / corrupted frames and the channel names seen, which
    :meth:`check_stuck_adc` / :meth:`check_stuck_digital` use to refuse unknown names.
    """

    def __init__(self):
        self.stuck_adc = {}
        self.stuck_digital = {}
        self.adc_channels = None
        self.digital_channels = None
        self.forwarded = {'adc': 0, 'digital': 0}
        self.corrupted = {'adc': 0, 'digital': 0}

    # -- configuration -------------------------------------------------------------
    _PARSERS = {'adc': parse_stuck_adc, 'digital': parse_stuck_digital}

    def _parse(self, kind, text):
        """Return the fault dict of a ``stuck_<kind>`` text (ValueError with the reason).

        Once frames have been seen, a channel they do not carry is refused too.
        """
        stuck = self._PARSERS[kind](text)
        seen = getattr(self, kind + '_channels')
        unknown = [] if seen is None else [name for name in stuck if name not in seen]
        if unknown:
            raise ValueError('stuck_%s channel(s) %s not in the frames (they carry %s)' % (
                kind, ', '.join(unknown), ', '.join(seen)))
        return stuck

    def _check(self, kind, text):
        try:
            self._parse(kind, text)
        except ValueError as error:
            return str(error)
        return None

    def check_stuck_adc(self, text):
        """Return why ``text`` is no valid ``stuck_adc`` setting, or None."""
        return self._check('adc', text)

    def check_stuck_digital(self, text):
        """Return why ``text`` is no valid ``stuck_digital`` setting, or None."""
        return self._check('digital', text)

    def set_stuck_adc(self, text):
        """Set the stuck ADC channels from a ``stuck_adc`` text (ValueError if invalid)."""
        self.stuck_adc = self._parse('adc', text)

    def set_stuck_digital(self, text):
        """Set the stuck digital inputs from a ``stuck_digital`` text (ValueError if invalid)."""
        self.stuck_digital = self._parse('digital', text)

    # -- frames --------------------------------------------------------------------
    @staticmethod
    def _apply(stuck, channels, values):
        if not stuck:
            return values, False
        out = None
        for i, name in enumerate(channels):
            forced = stuck.get(name)
            if forced is not None and values[i] != forced:
                if out is None:
                    out = list(values)
                out[i] = forced
        return (values, False) if out is None else (out, True)

    def _frame(self, kind, stuck, channels, values):
        seen = getattr(self, kind + '_channels')
        if seen is None or len(channels) != len(seen):
            setattr(self, kind + '_channels', tuple(channels))
        if len(channels) != len(values):
            raise ValueError('%d channels but %d values' % (len(channels), len(values)))
        self.forwarded[kind] += 1
        out, changed = self._apply(stuck, channels, values)
        if changed:
            self.corrupted[kind] += 1
        return out, changed

    def adc(self, channels, counts):
        """Return (counts to forward, corrupted?) of one ADC frame (ValueError if malformed).

        Units: counts (int16).
        """
        return self._frame('adc', self.stuck_adc, channels, counts)

    def digital(self, channels, states):
        """Return (states to forward, corrupted?) of one digital-input frame."""
        return self._frame('digital', self.stuck_digital, channels, states)


def stuck_adc_setting(text):
    """Return why ``text`` is no valid ``stuck_adc`` setting, or None (schema validator)."""
    return FrameCorruptor().check_stuck_adc(text)


def stuck_digital_setting(text):
    """Return why ``text`` is no valid ``stuck_digital`` setting, or None (schema validator)."""
    return FrameCorruptor().check_stuck_digital(text)


class _FaultRelayCallbacks:
    """Status, parameter and frame callbacks of ``FaultRelayNode`` (rclpy-free).

    Mixed into the node class of :func:`_make_node_class`, which imports rclpy only
    when the node is made; uses the node's ``corruptor``, ``diagnostics``,
    ``pub_adc``, ``pub_digital`` and ``get_logger``.
    """

    def _status_text(self):
        c = self.corruptor
        if not c.stuck_adc and not c.stuck_digital:
            return 'forwarding, no fault'
        return 'FAULT: stuck_adc %r, stuck_digital %r' % (
            format_stuck(c.stuck_adc), format_stuck(c.stuck_digital))

    def _check_faults(self, proposed):
        """Return why the proposed faults are refused, or None (channels of the frames seen).

        The schema's validators check the syntax; this check also knows the channels the
        frames carry (``check_all`` of ``declare_parameters``).
        """
        return (self.corruptor.check_stuck_adc(proposed['stuck_adc'])
                or self.corruptor.check_stuck_digital(proposed['stuck_digital']))

    def _on_change(self, changed):
        from crane_common.ros_diagnostics import OK, WARN
        try:
            if 'stuck_adc' in changed:
                self.corruptor.set_stuck_adc(changed['stuck_adc'])
            if 'stuck_digital' in changed:
                self.corruptor.set_stuck_digital(changed['stuck_digital'])
        except ValueError as error:   # validated before; never raise out of a callback
            self.get_logger().error('could not apply %s: %s' % (sorted(changed), error))
        c = self.corruptor
        self.diagnostics.set_status(WARN if c.stuck_adc or c.stuck_digital else OK,
                                    self._status_text())
        self.get_logger().info(self._status_text())

    def _report(self):
        c = self.corruptor
        for kind in ('adc', 'digital'):
            self.diagnostics.set_value('forwarded_%s' % kind, c.forwarded[kind])
            self.diagnostics.set_value('corrupted_%s' % kind, c.corrupted[kind])

    def _forward(self, kind, msg, field, publisher):
        """Publish ``msg`` with its ``field`` values corrupted by the ``kind`` faults."""
        try:
            values, changed = getattr(self.corruptor, kind)(msg.channels, getattr(msg, field))
        except ValueError as error:
            self.diagnostics.reject('io/%s_raw' % kind, '%s (forwarded unchanged)' % error)
            changed = False
        if changed:
            setattr(msg, field, values)
        publisher.publish(msg)

    def _on_adc(self, msg):
        self._forward('adc', msg, 'counts', self.pub_adc)
        if self.corruptor.forwarded['adc'] % 100 == 0:
            self._report()

    def _on_digital(self, msg):
        self._forward('digital', msg, 'state', self.pub_digital)


def _make_node_class():
    from rclpy.node import Node

    class FaultRelayNode(_FaultRelayCallbacks, Node):
        """ROS node ``fault_relay`` (see the module docstring)."""

        def __init__(self, **kwargs):
            from crane_common.ros_diagnostics import NodeDiagnostics, OK
            from crane_common.parameter_schema import package_schema
            from crane_common.qos import publisher_qos, sensor_qos
            from crane_common.ros_params import declare_parameters
            from crane_msgs.msg import AdcFrame, DigitalInputs
            super().__init__('fault_relay', **kwargs)
            self.diagnostics = NodeDiagnostics(self)
            self.corruptor = FrameCorruptor()
            values = declare_parameters(
                self, package_schema('crane_bringup.test_nodes', 'fault_relay'),
                on_change=self._on_change, check_all=self._check_faults)
            self.corruptor.set_stuck_adc(values['stuck_adc'])
            self.corruptor.set_stuck_digital(values['stuck_digital'])
            self.pub_adc = self.create_publisher(AdcFrame, 'io/adc', publisher_qos())
            self.pub_digital = self.create_publisher(DigitalInputs, 'io/digital',
                                                     publisher_qos())
            self.create_subscription(AdcFrame, 'io/adc_raw', self._on_adc, sensor_qos())
            self.create_subscription(DigitalInputs, 'io/digital_raw', self._on_digital,
                                     sensor_qos())
            self._report()
            self.diagnostics.set_status(OK, self._status_text())
            self.get_logger().info('fault_relay up: io/adc_raw -> io/adc, io/digital_raw -> '
                                   'io/digital; %s' % self._status_text())

    return FaultRelayNode


def main(args=None):
    """Run the fault_relay node."""
    from crane_common.node_run import run_node
    node_class = _make_node_class()
    run_node(lambda: node_class(), args=args)


if __name__ == '__main__':
    main()
