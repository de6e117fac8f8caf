"""Straight-line path and arctan speed profile of the soft-landing controller.

Thesis Sec. 4.2.2: path eq. 4.21, L_d(s) = L_0 + a s with slope a = y_d^s = -1 (one
metre of path pays out one metre of wire), and the speed assignment eq. 4.22 (Table 4.4,
App. A.5).  v(s) is the path speed ds/dt [1/s in path units]; the wire speed magnitude is
|a| v(s) [m/s].  ERRATA 36-39, 44 decide the readings:

- ``ends='thesis'`` reproduces A.5 exactly: the two arctan branches switch at
  s_1 + f (s_2 - s_1); the profile is not zero at the ends (v(s_1) = u_max/4 at Table
  4.4's shape, v(s_2) = u_max (1/2 - atan(a_3/a_2)/pi) = 7.95 mm/s at u_max = 0.5), and
  outside [s_1, s_2] the second branch continues (A.5's third branch).
- ``ends='lab'`` (ERRATA 39/44, lab column): the same arctan shapes, normalised so that
  the profile starts exactly at a given start speed and ends exactly at a stated
  touchdown speed, and it is one smooth function (no branch switch, no jump):

      g1(s) = (phi1(s) - phi1(s_1)) / (1 - phi1(s_1)),  phi1 = 1/2 + atan((s - s_1 - a_1)/a_2)/pi
      g2(s) = (phi2(s) - phi2(s_2)) / (phi2(s_1) - phi2(s_2)),
      phi2 = 1/2 + atan((s_2 - a_3 - s)/a_2)/pi
      |a| v(s) = v_end + (v_start + (u_max - v_start) g1(s) - v_end) g2(s)

  so v(s_1) = v_start, v(s_2) = v_end, v <= u_max; for s >= s_2 it stays at v_end with
  zero derivatives (the controller decides what happens past the end).  f is not used
  (the deceleration is placed by a_3, as it effectively is in eq. 4.22 too).

Derivatives (ERRATA 38): exact by default; ``thesis_derivatives=True`` reproduces A.5's
vds (missing 1/a_2) and vdss (wrong powers / numerator) for the reproduction run.
"""

import math

ENDS = ('lab', 'thesis')


def _finite(value, name):
    value = float(value)
    if not math.isfinite(value):
        raise ValueError('%s must be finite, got %r' % (name, value))
    return value


class SpeedProfile:
    """Arctan speed assignment v(s) of eq. 4.22 with path L_d(s) of eq. 4.21.

    Units: s and path lengths in m of wire (|a| = 1), speeds in m/s (wire) or 1/s (path).

    :param u_max: maximum wire speed [m/s] (Table 4.4: 0.1; A.4: 0.5), > 0
    :param s_end: s_2, end of the path [m] (Table 4.4: 12, A.4: 3), > s_start
    :param s_start: s_1 [m] (0)
    :param shape_a1, shape_a2, shape_a3: arctan shape parameters a_1, a_2, a_3 [m]
        (Table 4.4: 0.01, 0.01, 0.2; ERRATA 37: not the controller gains)
    :param f: branch-switch fraction, 0 < f < 1 (4/5), used by ``ends='thesis'``
    :param path_slope: a = y_d^s [-], nonzero (-1: L decreases as s grows)
    :param initial_wire_m: L_0 [m] of eq. 4.21 (A.4: 100)
    :param ends: ``'lab'`` or ``'thesis'`` (see module docstring)
    :param start_speed: v_start [m/s] wire speed at s_1, ``ends='lab'`` only, in (0, u_max]
    :param end_speed: v_end [m/s] touchdown wire speed at s_2, ``ends='lab'`` only,
        in (0, u_max]
    :param thesis_derivatives: use A.5's derivative formulas (ERRATA 38)
    """

    def __init__(self, u_max, s_end, s_start=0.0, shape_a1=0.01, shape_a2=0.01, shape_a3=0.2,
                 f=0.8, path_slope=-1.0, initial_wire_m=100.0, ends='lab', start_speed=None,
                 end_speed=None, thesis_derivatives=False):
        """Validate and store the profile parameters (ValueError with the reason)."""
        self.u_max = _finite(u_max, 'u_max')
        if self.u_max <= 0.0:
            raise ValueError('u_max must be > 0 m/s, got %r' % self.u_max)
        self.s_start = _finite(s_start, 's_start')
        self.s_end = _finite(s_end, 's_end')
        if not self.s_end > self.s_start:
            raise ValueError('s_end must be > s_start, got s_start=%r s_end=%r'
                             % (self.s_start, self.s_end))
        self.shape_a1 = _finite(shape_a1, 'shape_a1')
        self.shape_a2 = _finite(shape_a2, 'shape_a2')
        self.shape_a3 = _finite(shape_a3, 'shape_a3')
        if self.shape_a2 <= 0.0:
            raise ValueError('shape_a2 must be > 0, got %r' % self.shape_a2)
        self.f = _finite(f, 'f')
        if not 0.0 < self.f < 1.0:
            raise ValueError('f must satisfy 0 < f < 1, got %r' % self.f)
        self.path_slope = _finite(path_slope, 'path_slope')
        if self.path_slope == 0.0:
            raise ValueError('path_slope must be nonzero')
        self.initial_wire_m = _finite(initial_wire_m, 'initial_wire_m')
        if ends not in ENDS:
            raise ValueError('ends must be one of %s, got %r' % (ENDS, ends))
        self.ends = ends
        self.thesis_derivatives = bool(thesis_derivatives)
        self._k = self.u_max / (math.pi * abs(self.path_slope))   # u_max/(pi |y_d^s|)
        self._half = self.u_max / (2.0 * abs(self.path_slope))
        self.s_switch = self.s_start + self.f * (self.s_end - self.s_start)
        if ends == 'lab':
            if start_speed is None or end_speed is None:
                raise ValueError("ends='lab' needs start_speed and end_speed [m/s]")
            self.start_speed = _finite(start_speed, 'start_speed')
            self.end_speed = _finite(end_speed, 'end_speed')
            for name, val in (('start_speed', self.start_speed), ('end_speed', self.end_speed)):
                if not 0.0 < val <= self.u_max:
                    raise ValueError('%s must be in (0, u_max=%g] m/s, got %r'
                                     % (name, self.u_max, val))
            self._phi1_s1 = self._phi1(self.s_start)
            self._phi2_s1 = self._phi2(self.s_start)
            self._phi2_s2 = self._phi2(self.s_end)
            if not self._phi2_s1 - self._phi2_s2 > 1e-9 or not 1.0 - self._phi1_s1 > 1e-9:
                raise ValueError('profile shape degenerate for this s range (check shape_a1..a3)')
        else:
            if start_speed is not None or end_speed is not None:
                raise ValueError("start_speed/end_speed are only used with ends='lab'")
            self.start_speed = self.speed(self.s_start) * abs(self.path_slope)
            self.end_speed = self.speed(self.s_end) * abs(self.path_slope)

    # ----------------------------------------------------------------- path (eq. 4.21)
    def path(self, s):
        """Return L_d(s) = L_0 + a s [m] (eq. 4.21)."""
        return self.initial_wire_m + self.path_slope * s

    def path_ds(self, s):
        """Return dL_d/ds = a [-]."""
        return self.path_slope

    # ----------------------------------------------------------------- speed (eq. 4.22)
    def speed(self, s):
        """Return v(s) = ds/dt [1/s]."""
        return self.evaluate(s)[0]

    def dspeed_ds(self, s):
        """Return dv/ds [1/s per m]."""
        return self.evaluate(s)[1]

    def d2speed_ds2(self, s):
        """Return d2v/ds2 [1/s per m^2]."""
        return self.evaluate(s)[2]

    def wire_speed(self, s):
        """Return the desired wire speed magnitude |a| v(s) [m/s] (positive = paying out)."""
        return abs(self.path_slope) * self.evaluate(s)[0]

    def evaluate(self, s):
        """Return (v, dv/ds, d2v/ds2) at s (floats)."""
        if self.ends == 'thesis':
            return self._thesis(s)
        return self._lab(s)

    # ----------------------------------------------------------------- internals
    def _phi1(self, s):
        return 0.5 + math.atan((s - self.s_start - self.shape_a1) / self.shape_a2) / math.pi

    def _phi2(self, s):
        return 0.5 + math.atan((self.s_end - self.shape_a3 - s) / self.shape_a2) / math.pi

    def _lab(self, s):
        slope = abs(self.path_slope)
        if s >= self.s_end:
            return self.end_speed / slope, 0.0, 0.0
        if s < self.s_start:
            s = self.s_start
        a2 = self.shape_a2
        x1 = (s - self.s_start - self.shape_a1) / a2
        x2 = (self.s_end - self.shape_a3 - s) / a2
        r1 = 1.0 / (1.0 + x1 * x1)
        r2 = 1.0 / (1.0 + x2 * x2)
        n1 = 1.0 / (1.0 - self._phi1_s1)
        n2 = 1.0 / (self._phi2_s1 - self._phi2_s2)
        g1 = (0.5 + math.atan(x1) / math.pi - self._phi1_s1) * n1
        g1p = r1 / (math.pi * a2) * n1
        g1pp = -2.0 * x1 * r1 * r1 / (math.pi * a2 * a2) * n1
        g2 = (0.5 + math.atan(x2) / math.pi - self._phi2_s2) * n2
        g2p = -r2 / (math.pi * a2) * n2
        g2pp = -2.0 * x2 * r2 * r2 / (math.pi * a2 * a2) * n2
        span = self.u_max - self.start_speed
        plateau = self.start_speed + span * g1
        plateau_p = span * g1p
        plateau_pp = span * g1pp
        excess = plateau - self.end_speed
        v = self.end_speed + excess * g2
        vp = plateau_p * g2 + excess * g2p
        vpp = plateau_pp * g2 + 2.0 * plateau_p * g2p + excess * g2pp
        return v / slope, vp / slope, vpp / slope

    def _thesis(self, s):
        k, a1, a2, a3 = self._k, self.shape_a1, self.shape_a2, self.shape_a3
        s1, s2 = self.s_start, self.s_end
        if s1 <= s < self.s_switch:
            x = (s - s1 - a1) / a2
            v = k * math.atan(x) + self._half
            if self.thesis_derivatives:   # A.5 branch 1, verbatim
                vds = k * 1.0 / (1.0 + x * x)
                vdss = k * (2 * a1 - 2 * s + 2 * s1) / (
                    a2 ** 2 * ((a1 - s + s1) ** 2 / a2 ** 2 + 1) ** 2)
            else:
                r = 1.0 / (1.0 + x * x)
                vds = k * r / a2
                vdss = -2.0 * k * x * r * r / (a2 * a2)
            return v, vds, vdss
        # A.5 branches 2 and 3 (identical formulas): s >= s_switch, or outside [s1, s2]
        x = (s2 - a3 - s) / a2
        v = k * math.atan(x) + self._half
        if self.thesis_derivatives:
            vds = k * -1.0 / (1.0 + x * x)
            vdss = k * (a3 + 2 * s - 2 * s2) / (
                a2 ** 2 * ((10 * a1 + s - s2) ** 2 / a2 ** 2 + 1) ** 2)
        else:
            r = 1.0 / (1.0 + x * x)
            vds = -k * r / a2
            vdss = -2.0 * k * x * r * r / (a2 * a2)
        return v, vds, vdss
