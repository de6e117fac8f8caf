"""First-order low-pass filter for the gyro rates (thesis §5.2.3, eqs. 5.3-5.5).

Continuous filter (5.3/5.4): y(s)/x(s) = K / (tau s + 1).  Discretised as printed
(5.5, forward Euler)::

    y_{k+1} = y_k + (K x_k - y_k) * dt / tau

tau is a time constant in seconds (ERRATA 47): tau = 0.1 s (Table 6.1) is a cutoff of
1/(2 pi tau) = 1.59 Hz, not the "10 Hz" of §6.1, and a *larger* tau is a slower
filter.  The Euler pole is 1 - dt/tau (0.9 at dt = 10 ms); it is stable only for
dt < 2 tau and overshoots for dt > tau; this implementation caps dt/tau at 1 (a
step longer than tau, e.g. after a sensor gap, sets y = K x instead of overshooting
or diverging).  ``discretization='exact'`` uses the
zero-order-hold pole exp(-dt/tau) instead (stable for every dt); the default is the
thesis' Euler form.

Start-up (thesis silent): a fresh or reset filter without an initial value takes
K * x of its first sample as its state, so the output does not ramp up from zero.

Units: whatever the input has (rad/s for the gyros); tau and dt in seconds.
"""

import math

DISCRETIZATIONS = ('euler', 'exact')


def _check_tau(tau_s):
    tau_s = float(tau_s)
    if not (math.isfinite(tau_s) and tau_s > 0.0):
        raise ValueError('low-pass tau_s must be finite and > 0 [s], got %r' % tau_s)
    return tau_s


def _check_gain(gain):
    gain = float(gain)
    if not math.isfinite(gain):
        raise ValueError('low-pass gain K must be finite, got %r' % gain)
    return gain


class LowPassFilter:
    """Scalar first-order low-pass filter, eq. 5.5.

    :param tau_s: time constant [s], > 0 (Table 6.1: 0.1).
    :param gain: passband gain K [-] (Table 6.1: 1).
    :param discretization: 'euler' (eq. 5.5, default) or 'exact' (ZOH).
    :param initial_value: initial output, or None to start from K * first input.
    """

    def __init__(self, tau_s=0.1, gain=1.0, discretization='euler', initial_value=None):
        if discretization not in DISCRETIZATIONS:
            raise ValueError('discretization must be one of %s, got %r'
                             % (DISCRETIZATIONS, discretization))
        self._tau_s = _check_tau(tau_s)
        self._gain = _check_gain(gain)
        self.discretization = discretization
        self.reset(initial_value)

    @property
    def tau_s(self):
        """Time constant [s]; settable at runtime, the state is kept."""
        return self._tau_s

    @tau_s.setter
    def tau_s(self, value):
        self._tau_s = _check_tau(value)

    @property
    def gain(self):
        """Passband gain K [-]; settable at runtime, the state is kept."""
        return self._gain

    @gain.setter
    def gain(self, value):
        self._gain = _check_gain(value)

    @property
    def value(self):
        """Return the output y_k (None before the first sample without initial value)."""
        return self._y

    def reset(self, initial_value=None):
        """Reset the state to ``initial_value`` (None: take K * x of the next sample)."""
        if initial_value is None:
            self._y = None
        else:
            value = float(initial_value)
            if not math.isfinite(value):
                raise ValueError('initial_value must be finite, got %r' % value)
            self._y = value

    def pole(self, dt_s):
        """Return the discrete pole for a step dt_s [s] (1 - dt/tau for Euler)."""
        if self.discretization == 'euler':
            return 1.0 - dt_s / self._tau_s
        return math.exp(-dt_s / self._tau_s)

    def step(self, x, dt_s):
        """Advance by one sample and return the new output.

        :param x: input sample (finite).
        :param dt_s: time since the previous sample [s], > 0.
        :raises ValueError: non-finite input or dt_s <= 0.
        """
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise ValueError('low-pass dt_s must be finite and > 0 [s], got %r' % (dt_s,))
        if not math.isfinite(x):
            raise ValueError('low-pass input must be finite, got %r' % (x,))
        target = self._gain * x
        if self._y is None:
            self._y = target
            return target
        if self.discretization == 'euler':
            alpha = dt_s / self._tau_s
            if alpha > 1.0:
                alpha = 1.0
        else:
            alpha = 1.0 - math.exp(-dt_s / self._tau_s)
        self._y += (target - self._y) * alpha
        return self._y
