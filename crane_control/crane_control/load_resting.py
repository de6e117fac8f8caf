"""The law's load mass while the load rests on the ground (slack wire) (ROS-free).

:class:`LoadResting` is the load rule of the position control's safety supervisor
(:mod:`crane_control.safety`): while the winch reports a slack wire the law assumes no
load (tau_L = 0, eq. 3.22), when the wire is taut again the assumed mass; the switch
is confirmed for a taut wire and the mass ramps over ``load_transition_s``.
"""

import math

#: A taut wire must stay taut this long before the law assumes the load hangs again [s]
#: (:meth:`LoadResting.set_load_resting`; our choice: 50 control periods).
LOAD_HANG_CONFIRM_S = 0.5

#: The law's load mass moves between 0 and the assumed mass over this time [s] when the
#: load lands or hangs again (our choice).
LOAD_TRANSITION_S = 1.0


class LoadResting:
    """The load mass the law compensates: the assumed one, or none while the load rests.

    :param controller: the :class:`~crane_control.backstepping.BacksteppingController`
        whose load mass this sets; its mass at construction is the assumed one.
    """

    def __init__(self, controller):
        self.controller = controller
        self.assumed_load_mass_kg = float(controller.load_mass_kg)
        self.load_resting = False
        self.load_hang_confirm_s = LOAD_HANG_CONFIRM_S
        self.load_transition_s = LOAD_TRANSITION_S
        self._taut_since_s = None

    def restart(self):
        """Drop the taut-wire confirmation timed on the old stamps (source restart)."""
        self._taut_since_s = None

    def set_assumed_load_mass(self, load_mass_kg):
        """Set the mass of the hanging load the law compensates [kg] (ValueError if bad)."""
        self.controller.set_load_mass(load_mass_kg)      # validates
        self.assumed_load_mass_kg = float(load_mass_kg)
        if self.load_resting:
            self.controller.set_load_mass(0.0)

    def set_load_resting(self, resting, t_s=None):
        """Say whether the load rests on the ground (slack wire); returns True on a change.

        While it rests the law assumes no load (tau_L = 0, eq. 3.22: the wire no longer
        pulls on the tip); when it hangs again, :attr:`assumed_load_mass_kg`.  The plant
        unloads the tip in the same step (crane_sim.plant), so the command follows the
        physics; compensating the absent load instead pushes both arms up until they
        break loose from stiction and lift the load off again (README).

        A slack wire is taken at once; a taut one only after it has stayed taut for
        :attr:`load_hang_confirm_s` (time ``t_s`` [s]; None = at once): at the touchdown
        the flag flickers for a few periods (the load settles, the wire pays out), and
        switching the load model back and forth with it would step the currents by 1-2 A
        and give a second contact.
        """
        resting = bool(resting)
        if resting:
            self._taut_since_s = None
        elif self.load_resting and t_s is not None and self.load_hang_confirm_s > 0.0:
            if self._taut_since_s is None or t_s < self._taut_since_s:
                self._taut_since_s = float(t_s)
            if t_s - self._taut_since_s < self.load_hang_confirm_s:
                return False
        if resting == self.load_resting:
            return False
        self.load_resting = resting
        self._taut_since_s = None
        return True                     # the law's mass follows in advance_load_mass

    def advance_load_mass(self, dt):
        """Move the law's load mass towards its target by at most assumed / transition * dt.

        The tension does not vanish in one period at a touchdown either (the wire pays
        out, the load settles); a step of the assumed mass steps the currents while the
        tip still moves, and the arm can drop the load that hangs again for a moment.
        """
        target = 0.0 if self.load_resting else self.assumed_load_mass_kg
        mass = self.controller.load_mass_kg
        if mass == target:
            return
        if self.load_transition_s <= 0.0 or self.assumed_load_mass_kg <= 0.0:
            mass = target
        else:
            step = self.assumed_load_mass_kg * dt / self.load_transition_s
            mass = target if abs(target - mass) <= step else mass + math.copysign(
                step, target - mass)
        self.controller.set_load_mass(mass)
