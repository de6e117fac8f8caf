"""The plant node's I/O rules, ROS-free: commands, hold state, lockstep and real-time timing.

The ``plant`` node (:mod:`crane_sim.plant_node`) translates messages, owns the
parameters and the timers; the rules it applies live here:

* **Commands** (DESIGN.md, CONTRIBUTING.md "Bad input"): :func:`currents_from_command`
  and :func:`winch_from_command` check an ``io/actuator_currents`` / ``io/winch_command``
  and raise ``ValueError`` with the reason; :class:`CommandHold` keeps the newest valid
  commands with their arrival (sim time) and hands the plant either them or the safe
  state (zero currents, brake on) when a command is older than ``command_timeout`` or
  while ``estop`` is true, as the lab PLC's hard estop does.
* **Parameters**: the :class:`~crane_sim.plant.Plant` of the node parameters and their
  run-time changes, the checks of ``lockstep_expected_readers``,
  ``lockstep_required_commands`` and the rule that ``1/frequency`` is a whole multiple
  of ``physics_dt`` (:func:`period_steps`).
* **Lockstep**: the answers a sample waits for (:class:`LockstepAnswers`) and when
  sample 0 goes out (:class:`SampleZeroGate`); the **real-time catch-up**
  (:func:`catch_up`).

Units: SI; times in integer nanoseconds where the node keeps them so.
"""

import math

from crane_description.parameters import load_parameters

from crane_sim.conventions import JOINT_NAMES, WINCH_MODES
from crane_sim.plant import Plant
from crane_sim.sensor_emulation import with_base_gyro

NANOSECONDS = 1000000000

MAX_CATCH_UP_PERIODS = 50
"""Real time: a plant behind the clock by more periods re-bases its stamps [-]."""

COMMAND_TOPICS = ('io/actuator_currents', 'io/winch_command')
"""The command topics the plant subscribes to (relative)."""

SAMPLE_TOPICS = ('io/adc', 'io/digital', 'io/winch', 'sim/joint_states', '/clock')
"""The sample topics (relative; /clock absolute), in the order of the plant's writers."""

READER_MATCH_SETTLE_S = 0.25
"""Lockstep: sample 0 goes out once every expected reader has been matched this long [s wall].

The writer's match can come before the reader has matched the writer in turn, and a
reader that has not yet discards the sample (sample 0 is published once, VOLATILE);
``test_plant_node.py`` checks that every reader gets sample 0.
"""


def stamp_ns(stamp):
    """Return a builtin_interfaces/Time ``stamp`` (``sec``, ``nanosec``) in ns."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def parse_expected_readers(value):
    """Return ``{topic: count}`` of a lockstep_expected_readers value (ValueError if bad)."""
    out = {}
    for entry in value:
        if not entry:
            continue
        topic, sep, count = entry.rpartition(':')
        if not sep or topic not in SAMPLE_TOPICS:
            raise ValueError("entry %r is not 'topic:count' with topic one of %s"
                             % (entry, ', '.join(SAMPLE_TOPICS)))
        try:
            number = int(count)
        except ValueError:
            raise ValueError('entry %r: count %r is not an integer' % (entry, count)) from None
        if not 0 <= number <= 1000:
            raise ValueError('entry %r: count must be in [0, 1000]' % (entry,))
        out[topic] = number
    return out


def period_steps(frequency, physics_dt):
    """Return physics steps per period, or None if 1/frequency is no multiple of dt."""
    period = 1.0 / frequency
    steps = int(round(period / physics_dt))
    if steps < 1 or abs(steps * physics_dt - period) > 1e-9:
        return None
    return steps


def check_all(values):
    """Return None if the node's parameters agree with each other, else the reason."""
    if period_steps(values['frequency'], values['physics_dt']) is None:
        return ('1/frequency = %.9g s must be a whole multiple of physics_dt = %.9g s'
                % (1.0 / values['frequency'], values['physics_dt']))
    return None


def plant_from_parameters(params):
    """Return the :class:`Plant` of the node parameters ``params`` (name -> value).

    ``crane_parameters`` (a YAML path) or else ``preset`` gives the physical parameters;
    ``base_gyro`` adds the base gyro the thesis planned (§5.1.3).
    """
    source = params['crane_parameters'] or params['preset']
    if params['base_gyro']:
        source = with_base_gyro(load_parameters(source))
    return Plant(
        source, load_mass_kg=params['load_mass'], initial_positions=params['initial_positions'],
        initial_wire_on_reel=params['initial_wire_on_reel'],
        ground_height=params['ground_height'], seed=params['seed'],
        physics_dt=params['physics_dt'], noise_scale=params['noise_scale'],
        winch_speed_kp=params['winch_speed_kp'], winch_speed_ki=params['winch_speed_ki'])


def apply_plant_parameters(plant, changed):
    """Apply the run-time settable plant parameters among ``changed`` (name -> value)."""
    if 'load_mass' in changed:
        plant.set_load_mass(changed['load_mass'])
    if 'ground_height' in changed:
        plant.set_ground_height(changed['ground_height'])
    if 'winch_speed_kp' in changed:
        plant.speed_loop.kp = changed['winch_speed_kp']
    if 'winch_speed_ki' in changed:
        plant.speed_loop.ki = changed['winch_speed_ki']


def currents_from_command(joints, values, previous):
    """Return the current setpoints [A] after an io/actuator_currents command.

    Joints not named keep their setpoint from ``previous``.

    :raises ValueError: lengths differ, no joints, a repeated or unknown joint name, a
        current that is not finite (the reason of the rejection).
    """
    joints = list(joints)
    values = list(values)
    if len(joints) != len(values):
        raise ValueError('%d joint names but %d currents' % (len(joints), len(values)))
    if not joints:
        raise ValueError('no joints')
    if len(set(joints)) != len(joints):
        raise ValueError('duplicate joint names %s' % joints)
    currents = list(previous)
    for name, value in zip(joints, values):
        if name not in JOINT_NAMES:
            raise ValueError('unknown joint %r (known: %s)' % (name, ', '.join(JOINT_NAMES)))
        if not math.isfinite(value):
            raise ValueError('current of %s is %r' % (name, value))
        currents[JOINT_NAMES.index(name)] = float(value)
    return currents


def winch_from_command(mode, voltage, speed):
    """Return ``(mode, voltage [V], speed [m/s])`` of an io/winch_command.

    :raises ValueError: an unknown mode or a voltage or speed that is not finite.
    """
    if mode not in WINCH_MODES:
        raise ValueError('unknown mode %d' % mode)
    if not (math.isfinite(voltage) and math.isfinite(speed)):
        raise ValueError('voltage %r / speed %r not finite' % (voltage, speed))
    return int(mode), float(voltage), float(speed)


class CommandHold:
    """The newest valid commands, when they arrived, the estop, and what the plant gets.

    Times are sim time [ns].  Before the first command the plant is in the safe state.
    """

    def __init__(self):
        """Start with no command and the estop released."""
        self.currents = [0.0, 0.0, 0.0]
        self.currents_time_ns = None
        self.winch = (0, 0.0, 0.0)
        self.winch_time_ns = None
        self.estop = False

    def set_currents(self, currents, now_ns):
        """Take valid current setpoints [A] that arrived at sim time ``now_ns``."""
        self.currents = currents
        self.currents_time_ns = now_ns

    def set_winch(self, command, now_ns):
        """Take a valid winch command ``(mode, voltage, speed)`` that arrived at ``now_ns``."""
        self.winch = command
        self.winch_time_ns = now_ns

    @staticmethod
    def _fresh(arrival_ns, now_ns, timeout_ns):
        return arrival_ns is not None and (now_ns - arrival_ns) <= timeout_ns

    def apply(self, plant, now_ns, timeout_s):
        """Hand ``plant`` the commands or the hold state; return why it holds, or None.

        :param now_ns: sim time [ns]; :param timeout_s: ``command_timeout`` [s].
        """
        timeout_ns = timeout_s * NANOSECONDS
        currents_ok = not self.estop and self._fresh(self.currents_time_ns, now_ns, timeout_ns)
        winch_ok = not self.estop and self._fresh(self.winch_time_ns, now_ns, timeout_ns)
        plant.set_actuator_currents(self.currents if currents_ok else (0.0, 0.0, 0.0))
        if winch_ok:
            plant.set_winch_command(*self.winch)
        else:
            plant.set_winch_command(0)
        if self.estop:
            return 'estop: zero currents, brake on'
        expired = []
        if not currents_ok and self.currents_time_ns is not None:
            expired.append('io/actuator_currents (currents zero)')
        if not winch_ok and self.winch_time_ns is not None:
            expired.append('io/winch_command (brake on)')
        return ('command timeout: ' + ', '.join(expired)) if expired else None


class LockstepAnswers:
    """Lockstep: the stamp each command topic answered last, and how far a driver published.

    A controller stamps its command with the stamp of the sensor sample it was computed
    from (DESIGN.md), so a command answers the sample of its stamp; a command rejected as
    invalid still answers it.  A topic is waited for when it is required
    (``lockstep_required_commands``) or has a publisher.
    """

    def __init__(self, streams):
        """Take ``streams``: (key, topic, callable returning its publisher count) each."""
        self.streams = tuple(streams)
        self.answer_ns = {key: None for key, _, _ in self.streams}
        self.driver_ns = None

    def record(self, key, stamp_ns):
        """Note that the command topic ``key`` answered the sample stamped ``stamp_ns``."""
        self.answer_ns[key] = stamp_ns

    def record_driver(self, ns):
        """Note a scenario driver's ``lockstep/driver_time`` [ns] (it never goes back)."""
        if self.driver_ns is None or ns > self.driver_ns:
            self.driver_ns = ns

    def answered(self, stamp_ns, required):
        """Return True when every command topic with a publisher (or required) answered."""
        for key, topic, publishers in self.streams:
            if self.answer_ns[key] != stamp_ns and (topic in required or publishers() > 0):
                return False
        return True

    def ready(self, t_k_ns, period_ns, required, wait_for_driver):
        """Return True when sample ``t_k`` is answered (and the driver is past it)."""
        if wait_for_driver and (self.driver_ns is None or self.driver_ns < t_k_ns + period_ns):
            return False
        return self.answered(t_k_ns, required)

    def required_matched(self, required):
        """Return True when every required command topic has a matched publisher."""
        return all(publishers() > 0 for _, topic, publishers in self.streams
                   if topic in required)


def short_writers(writers, expected):
    """Return ['topic matched/needed', ...] of the sample writers short of readers.

    :param writers: (relative topic, topic name, readers the graph shows, readers the
        writer has matched) per writer.
    :param expected: ``{relative topic: count}`` of ``lockstep_expected_readers``.
    """
    short = []
    for relative, name, discovered, matched in writers:
        needed = max(discovered, expected.get(relative, 0))
        if matched < needed:
            short.append('%s %d/%d' % (name, matched, needed))
    return short


class SampleZeroGate:
    """Lockstep: decides when sample 0 goes out (it is published once).

    Every reader the plant's writers must reach is matched for
    :data:`READER_MATCH_SETTLE_S`, or ``lockstep_timeout`` passed with readers short.
    """

    def __init__(self, settle_s=READER_MATCH_SETTLE_S):
        """Start with no reader matched; ``settle_s`` [s wall]."""
        self.settle_s = settle_s
        self._matched_since = None

    def ready(self, short, now_s, deadline_s):
        """Return True when sample 0 may go out.

        :param short: the writers still short of readers (empty: all matched).
        :param now_s: monotonic time [s]; :param deadline_s: end of the wait [s].
        """
        if short:
            self._matched_since = None
        elif self._matched_since is None:
            self._matched_since = now_s
        settled = not short and now_s - self._matched_since >= self.settle_s
        return settled or (bool(short) and now_s >= deadline_s)


def catch_up(behind_ns, period_ns, max_periods=MAX_CATCH_UP_PERIODS):
    """Return (periods to simulate without publishing, ns to re-base the stamps by).

    Real time: the sample stamps are the node clock at the start plus simulated time.  A
    tick that comes more than a period late (a busy host) is caught up, so that simulated
    time keeps pace with the clock (the physics does not wait): the periods missed are
    simulated with the commands at hand and not published (the subscribers see the gap in
    the stamps).  Behind by more than ``max_periods`` (a stall, a pause), the stamps are
    re-based instead.

    :param behind_ns: node clock minus the stamp the next sample would have [ns].
    """
    missed = behind_ns // period_ns if behind_ns > 0 else 0
    if missed > max_periods:
        return 0, missed * period_ns
    return missed, 0
