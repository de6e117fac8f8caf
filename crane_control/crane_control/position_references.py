"""Reference inputs of the position control core: targets, streams, open-loop rates (ROS-free).

:class:`ReferenceInputs` is the part of
:class:`crane_control.position_control.PositionControlCore` that takes references
(a mixin: it works on the core's reference generator, feedback and hold state).
Targets are shaped by :class:`crane_control.reference.ReferenceGenerator` (Sec. 4.1,
Table 4.3); a target sent before the first sample or while holding is kept and applied
after the re-hold at the measured position.

Joints without feedback (crane_control README, "Joints without feedback"): the
lower and upper arm must be measured; the base joint (theta1) may not be, the lab's
base gyro was defective (Sec. 5.1.3).  "Feedback" = the joint is in the sample.

* A position reference (target or stream) for a joint without feedback is refused
  (:class:`~crane_control.joint_state.NoFeedbackError`, counted in :attr:`PositionControlCore.
  references_without_feedback`).  Before the first sample it is not known which joints
  have feedback: a target is kept and judged at the first sample (dropped and counted
  there if its joint is missing), a stream sample is ignored as for any joint.
* Such a joint is driven open loop instead (:meth:`PositionControlCore.
  set_open_loop_rate`): a rate request becomes a current through the model's
  inverse dynamics of the slew, ``tau_1 = D11(q) theta1'' + (C q')_1`` (eq. 3.19; D is
  block diagonal, so the base row needs no arm acceleration), with the rate shaped by
  the joint's speed and acceleration limits and braked to rest when the request is
  older than the stream timeout.  No angle is known, so no joint limit applies; the
  holds (estop, stale data, stall, park) give it zero current like every joint.
  Without a request its current is 0 A and its reference follows the last known angle.
* A joint with feedback that the controller has never been asked to move is not
  engaged either (0 A, reference at the measured angle) until a reference names it:
  for the base that leaves the standstill for a gyro calibration (a base held on a
  dead-reckoned angle turns at minus the gyro bias, and its gyro then reads zero).
  The arms are engaged from the first sample.
"""

import math

from crane_control.joint_state import (JOINT_NAMES, MAX_ABS_ACCELERATION_RAD_S2,
                                       MAX_ABS_POSITION_RAD, MAX_ABS_VELOCITY_RAD_S,
                                       NoFeedbackError, NUM_JOINTS)
from crane_control.reference import ReferenceGenerator


class ReferenceInputs:
    """Targets, streams, open-loop rate requests and feedback of the core (module doc)."""

    def _reference_time(self, t):
        if t is None:
            return self.last_sample_s if self.last_sample_s is not None else 0.0
        return float(t)

    def _current_reference_position(self):
        if self.last_output is not None:
            return list(self.last_output.reference.position)
        return list(self.generator.active_target)

    def set_target(self, positions_rad):
        """Shape a move to ``positions_rad`` ({joint index: rad}); others keep their target.

        Before the first sample, and while holding (stale data, estop), the target is
        kept and applied after the (re)hold.  The trapezoid starts at the latest sample
        time.
        :raises NoFeedbackError: after applying the others, if it asks a joint without
            feedback to move (module docstring).
        """
        positions = self._check_joint_dict('positions_rad', positions_rad, MAX_ABS_POSITION_RAD)
        refused = self._without_feedback(positions)
        self._engage(positions)
        if not self.started or self._rehold or (self.holding and not self.stalled):
            # applied after the (re)hold at the next valid sample, which would otherwise
            # replace it with the measured position (also parked or stalled: a re-hold
            # is due after stale data there too)
            self._pending_target.update(positions)
        elif positions:
            target = list(self.generator.active_target)
            for i, p in positions.items():
                target[i] = p
            self.generator.set_target(self._reference_time(None), target)
        if refused:
            raise NoFeedbackError(self.last_without_feedback)

    def set_stream(self, t, positions_rad, velocities_rad_s=None, accelerations_rad_s2=None):
        """Follow a stream sample given at ``t`` (None = latest sample time).

        The dicts map joint index -> value; velocities / accelerations default to 0.
        Joints not named are frozen at their present reference position.  Ignored
        (returns False) before the first sample.
        :raises NoFeedbackError: after applying the others, if it asks a joint without
            feedback to move (module docstring).
        """
        positions = self._check_joint_dict('positions_rad', positions_rad, MAX_ABS_POSITION_RAD)
        velocities = self._check_joint_dict('velocities_rad_s', velocities_rad_s or {},
                                            MAX_ABS_VELOCITY_RAD_S)
        accelerations = self._check_joint_dict('accelerations_rad_s2',
                                               accelerations_rad_s2 or {},
                                               MAX_ABS_ACCELERATION_RAD_S2)
        if not self.started:
            return False
        refused = self._without_feedback(positions, velocities, accelerations)
        self._engage(positions)
        if positions:
            p = self._current_reference_position()
            v = [0.0] * NUM_JOINTS
            a = [0.0] * NUM_JOINTS
            for i, value in positions.items():
                p[i] = value
                v[i] = velocities.get(i, 0.0)
                a[i] = accelerations.get(i, 0.0)
            self.generator.set_stream(self._reference_time(t), p, v, a)
        if refused:
            raise NoFeedbackError(self.last_without_feedback)
        return True

    def set_feedback(self, present):
        """Say which joints the newest sample contains (3 bools); :meth:`update` does too.

        A node calls it before it applies the references due at that sample, so that
        they are judged against it (the first sample included).
        """
        present = tuple(bool(v) for v in present)
        if len(present) != NUM_JOINTS:
            raise ValueError('present needs 3 entries, got %d' % len(present))
        if not present[0]:
            self._engaged[0] = False     # taken over again by a reference once it is back
        self.feedback = present

    def _without_feedback(self, positions, velocities=None, accelerations=None,
                          present=None, held=None):
        """Take the joints without feedback out of the reference dicts (in place).

        An entry that asks such a joint to stay where its reference is, at rest (within
        1e-9 rad; a scenario that names all three joints with the base at its start), is
        no motion and goes silently; any other is refused: counted in
        :attr:`references_without_feedback` with the reason in
        :attr:`last_without_feedback`.  Returns the refused joint names.
        ``present`` / ``held``: the feedback and reference positions to judge against
        (default :attr:`feedback`, the present reference).
        """
        present = self.feedback if present is None else present
        if present is None:
            return []
        velocities = {} if velocities is None else velocities
        accelerations = {} if accelerations is None else accelerations
        held = self._current_reference_position() if held is None else held
        refused = []
        for i in sorted(positions):
            if present[i]:
                continue
            still = (abs(positions.pop(i) - held[i]) <= 1e-9
                     and not velocities.pop(i, 0.0) and not accelerations.pop(i, 0.0))
            if not still:
                refused.append(JOINT_NAMES[i])
        if refused:
            self.references_without_feedback += 1
            self.last_without_feedback = (
                'no feedback for %s (not in joint_states): a position reference needs the '
                'measured state; the other joints apply; send a velocity-only (open-loop) '
                'reference to drive it' % ', '.join(refused))
        return refused

    def _engage(self, joints):
        """Take the named joints over for closed-loop control (from their measured angle)."""
        if self.feedback is None:
            return
        for i in joints:
            if not self._engaged[i] and self.feedback[i]:
                self._engaged[i] = True
                if self.started and self._base_position is not None and i == 0:
                    self.generator.hold_joint(0, self._base_position)

    def set_open_loop_rate(self, t, rates_rad_s):
        """Drive joints without feedback open loop at ``rates_rad_s`` ({index: rad/s}).

        The request holds until the next one; older than the stream timeout (from ``t``,
        None = the latest sample time) the joint brakes to rest.  Returns False (ignored)
        before the first sample, when it is not known which joints have feedback.
        :raises ValueError: a joint with feedback (use a position reference), a bad
            index or |rate| > 20 rad/s (nothing changes).
        """
        rates = self._check_joint_dict('rates_rad_s', rates_rad_s, MAX_ABS_VELOCITY_RAD_S)
        if self.feedback is None:
            return False
        measured = [JOINT_NAMES[i] for i in sorted(rates) if self.feedback[i]]
        if measured:
            raise ValueError('%s has feedback: send a position (+ velocity) reference; '
                             'open-loop rate commands are for joints without feedback'
                             % ', '.join(measured))
        self.open_loop.request(self._reference_time(t), rates)
        return True

    def _open_loop_active(self):
        """Return True while an open-loop joint moves or a fresh request asks it to."""
        return self.open_loop.active(self._reference_time(None),
                                     self.generator.stream_timeout_s)

    @staticmethod
    def _check_joint_dict(name, values, bound):
        """Return {joint index: float}; ValueError for a bad index or |value| > bound."""
        out = {}
        for key, value in (values.items() if type(values) is dict else dict(values).items()):
            i = int(key)
            if i < 0 or i >= NUM_JOINTS:
                raise ValueError('%s: joint index %r out of range' % (name, key))
            value = float(value)
            if not -bound <= value <= bound:        # also False for NaN
                if not math.isfinite(value):
                    raise ValueError('%s[%d] must be finite, got %r' % (name, i, value))
                raise ValueError('%s[%d] = %r beyond the plausible |%g|'
                                 % (name, i, value, bound))
            out[i] = value
        return out

    def configure_reference(self, limit_margin_rad=None, max_joint_speed_rad_s=None,
                            max_joint_acceleration_rad_s2=None, stream_timeout_s=None):
        """Rebuild the reference generator with new limits (validated; None = keep).

        The new generator holds the present reference position (a running move or
        stream ends there; send the target again).
        """
        old = self.generator
        margin = self._margins(old) if limit_margin_rad is None else limit_margin_rad
        generator = make_generator(
            self.controller.model, margin,
            old.max_velocity_rad_s if max_joint_speed_rad_s is None else max_joint_speed_rad_s,
            old.max_acceleration_rad_s2 if max_joint_acceleration_rad_s2 is None
            else max_joint_acceleration_rad_s2,
            old.stream_timeout_s if stream_timeout_s is None else stream_timeout_s)
        if self.started:
            generator.hold(self._reference_time(None), self._current_reference_position())
        self.generator = generator

    def _margins(self, generator):
        return tuple(g - float(lo) for g, lo in zip(generator.lower_rad,
                                                    self.controller.model.joint_lower_limits))


def make_generator(model, limit_margin_rad, max_joint_speed_rad_s,
                   max_joint_acceleration_rad_s2, stream_timeout_s):
    """Return a :class:`ReferenceGenerator` on the model's joint limits (Table 4.3)."""
    return ReferenceGenerator(
        [float(v) for v in model.joint_lower_limits], [float(v) for v in model.joint_upper_limits],
        margin_rad=_triple(limit_margin_rad), max_velocity_rad_s=_triple(max_joint_speed_rad_s),
        max_acceleration_rad_s2=_triple(max_joint_acceleration_rad_s2),
        stream_timeout_s=stream_timeout_s)


def _triple(value):
    if isinstance(value, (int, float)):
        return (float(value),) * NUM_JOINTS
    return tuple(float(v) for v in value)
