# Measured values of the known misses (crane_bringup.metric_specs.KNOWN_MISSES, and the
# MetricSpec.known_miss rows whose cause was read from measured numbers), in-process, seed 0
# (InProcessLab defaults), in the metric's SI unit (rad, m, m/s, s). test_inprocess.py checks
# every entry against its run to the 4 digits given here; when a change of the cores moves a
# value, the new value goes here (and the old and new ones into the commit message).
# `measured` keeps what else the cause was read from in the same run.
- {preset: lab, scenario: lift, load_kg: 0.0, metric: max estimator error, value: 0.03564,
   measured: 'the upper arm breaks loose at 31 deg/s at 3.27 s; the estimate lags it by 2.04 deg
     (seeds 1 and 2: 1.27 and 1.49 deg, inside the 2 deg bound)'}
- {preset: lab, scenario: lab_day, load_kg: 0.0, metric: 'heave: lower arm excursion',
   value: 0.02542,
   measured: 'the lower arm ends the sine at 43.3 deg, enters the heave 1.46 deg low and creeps
     back 43.54 -> 44.81 deg'}
- {preset: lab, scenario: heave, load_kg: 16.0, metric: max upper error after 2 s,
   value: 0.08680,
   measured: 'the upper arm stays at -50.5..-51 deg, 4 deg above the heave mean, at -1.4..-2.5 A'}
- {preset: lab, scenario: heave, load_kg: 16.0, metric: RMS upper error after 2 s,
   value: 0.04102}
- {preset: lab, scenario: lower, load_kg: 16.0, metric: final error by 10 s after the ramp,
   value: 0.01851,
   measured: '10 s after the ramp the lower arm 1.06 deg above, the upper 0.57 deg below its
     reference'}
- {preset: thesis, scenario: lab_day, load_kg: 16.0,
   metric: 'lower: max error from 5 s after the ramp', value: 0.001023,
   measured: 'g_hat = K_i xi 10.96 at the ramp start, 5.3 during the ramp; lower-arm error
     0.83e-3 rad at 11 s (the lower scenario alone, from xi(0) = 0: 0.52e-3, settled in 2.8 s)'}
- {preset: thesis, scenario: lab_day, load_kg: 16.0, metric: 'lower: settling time (1e-3 rad)',
   value: 5.660}
- {preset: thesis, scenario: lab_day, load_kg: 16.0, metric: 'lift: max tracking error',
   value: 0.01387,
   measured: 'g_hat = K_i xi 6.76 at the ramp start (the lift needs 11-13); the peak at 1.05 s
     into the ramp (the lift scenario alone: 1.17e-2 rad at 0.4 s)'}
- {preset: thesis, scenario: lab_day, load_kg: 6.0, metric: 'lift: max tracking error',
   value: 0.009119, measured: 'the pass of a known miss'}
- {preset: lab, scenario: heave, load_kg: 6.0, metric: RMS upper error after 2 s,
   value: 0.02889}
- {preset: lab, scenario: lab_day, load_kg: 16.0, metric: 'heave: max upper error after 2 s',
   value: 0.1092}
- {preset: lab, scenario: lab_day, load_kg: 16.0, metric: 'heave: RMS upper error after 2 s',
   value: 0.06558}
- {preset: lab, scenario: lab_day, load_kg: 16.0,
   metric: 'lower: final error by 10 s after the ramp', value: 0.02057}
- {preset: lab, scenario: lab_day, load_kg: 16.0, metric: 'heave: lower arm excursion',
   value: 0.05694}
- {preset: lab, scenario: lab_day, load_kg: 6.0, metric: 'heave: RMS upper error after 2 s',
   value: 0.02773}
- {preset: lab, scenario: lab_day, load_kg: 6.0, metric: 'heave: lower arm excursion',
   value: 0.06808,
   measured: 'the true lower angle stays at 41.10 deg through the heave, at 5.2-7 A'}
- {preset: lab, scenario: lab_day, load_kg: 6.0,
   metric: 'lower: final error by 10 s after the ramp', value: 0.01262,
   measured: 'the pass of a known miss'}
- {preset: thesis, scenario: lift, load_kg: 16.0, metric: max tracking error, value: 0.01166,
   measured: 'the peak 0.22 s into the ramp (static sag of xi(0) = 0 plus the lag without
     feed-forward)'}
- {preset: thesis, scenario: soft_landing, load_kg: 16.0, metric: max |path error| after 1 s,
   value: 0.01039,
   measured: 'the law at +-24 V in 75 % of the landing periods; with control_period_s=0.001
     1.353e-3 m'}
- {preset: thesis, scenario: soft_landing, load_kg: 16.0, metric: max |speed error| after 1 s,
   value: 0.03131, measured: 'with control_period_s=0.001 0.02074 m/s'}
- {preset: thesis, scenario: soft_landing, load_kg: 16.0, metric: final speed error,
   value: 0.01747, measured: 'with control_period_s=0.001 1.4e-7 m/s'}
