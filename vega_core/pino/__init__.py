"""PINO: estimate a car's physical parameters (Cd, Crr, m, P_aux, eta, mu) from real drive logs.

Pipeline
--------
``logs.py`` (Tesla / BMW i3 CSV -> :class:`~vega_core.pino.logs.DriveLog`, 10 Hz grid, gaps flagged) ->
``operator.py`` (1-D Fourier neural operator: window -> six bounded parameters) -> ``estimate.py``
(physics refinement of the same hybrid loss on the window, test-time optimisation) -> vehicle JSON for
``vega plan --vehicle FILE``. ``baseline.py`` is plain least squares of the same equation; ``convergence.py``
re-estimates over growing windows into a rerun recording. All power comes from
:func:`vega_core.energy.physics.battery_power_w` (no equation is re-typed here).

CLI::

    vega pino train [--steps N] [--tiny]                  # ~3-5 min on 2 CPU cores -> assets/pino/
    vega pino estimate --csv FILE [--json] [--save-vehicle OUT.json] [--mass-kg M] [--t0 S --t1 S] [--force]
                       [--flat]
    vega pino convergence --csv FILE --rrd OUT.rrd [--svg OUT.svg] [--step-s 30] [--max-s 900]
    vega pino baseline --csv TRAIN [--test-csv TEST] [--json]

Bad input is refused with exit code 2 and a one-line message before anything is written: a corrupt or truncated
``.gz`` log, an output (``--save-vehicle``, ``--rrd``, ``--svg``) that is a folder or one of the inputs,
``--battery-kwh`` outside what ``vega plan`` accepts (0.5-1000 kWh), and an estimate whose battery-power fit on
its own window has R^2 < 0.5 (e.g. the power sign flipped: the message says so) unless ``--force`` is given
(then the vehicle file carries a ``warnings`` list). Vehicle files are written atomically.

Operator input: the issue/paper describe the map as H(v, a) -> parameters; here the window also carries the
measured battery power P (plus v*a, v^3, [P > 0] and the fixed area A as channels), because the parameters are
unobservable from kinematics alone -- the same car can be driven with any (v, a). Once estimated, the
parameters predict power from (v, a) only (planning, held-out fits).

Parameter ranges (``space.py``; the operator's sigmoid outputs map into them, so estimates cannot leave them)
--------------------------------------------------------------------------------------------------------
========  ===============  ===================================================================
param     range            why
========  ===============  ===================================================================
Cd        0.15 - 0.50      streamlined EV sedans ~0.20 to boxy SUVs / vans ~0.45
Crr       0.004 - 0.020    low-rolling-resistance EV tyres 0.006-0.010; winter/worn/soft to 0.02
m         800 - 3500 kg    smallest EVs (~900 kg curb) to heavy SUVs / pickups with payload
P_aux     0 - 8000 W       electronics ~0.3 kW; full winter cabin heating up to ~6-7 kW
eta       0.60 - 0.98      battery-to-wheel traction efficiency (inverter, motor, gearbox)
mu        0.20 - 0.95      share of negative wheel power recovered into the battery
========  ===============  ===================================================================
The frontal area A is a fixed per-vehicle constant (Tesla Model 3: 2.22 m^2, NREL FASTSim; BMW i3: 2.38 m^2).

Hybrid loss (``losses.py``; power scaled by 10 kW so terms are O(1))
--------------------------------------------------------------------
``L = 1.0 * mean((P_data - P_pred)^2) + 0.5 * (mean P_data - mean P_pred)^2 + 1e-3 * range barrier
+ w_prior * sum(((z - z_ref) / 0.1)^2) [+ 1.0 * sum((z - z_true)^2) on synthetic windows]``

* data term: measured vs predicted battery power (P_pred from the battery-power equation with the predicted
  parameters), valid samples only;
* physics residual (lambda = 0.5): energy balance over the window (mean power), what the planner consumes;
* range prior (1e-3): quadratic barrier in the outer 2 % of each range;
* smoothness/anchor prior (refinement only, 0 in training), centred on the operator's estimate: its weight is
  set as a Gaussian posterior would, ``w_prior = (MSE / (10 kW)^2) / N_eff`` with MSE from a first pass at
  1e-8 and ``N_eff = N / tau`` (tau = integrated autocorrelation time of the residuals: ~3.5 samples on
  synthetic drives, ~15 on the Tesla log, giving w ~ 4e-6 and 3e-5). It decides only what the data cannot
  see (the degenerate direction, Cd vs Crr in slow traffic) and does not bias well-determined parameters;
  a convergence run warm-starts each window from the previous estimate;
* supervised term (1.0): synthetic windows with known parameters (training only).

Identifiability (measured, not assumed)
--------------------------------------
The flat-road (and graded) battery-power equation is *exactly* invariant under
``(Cd, Crr, m, P_aux, eta, mu) -> (s Cd, Crr, s m, P_aux, s eta, mu / s)`` for any s > 0 (traction terms are
divided by eta, regen terms multiplied by mu; every mechanical term is proportional to Cd or m; see
``tests/test_pino.py::test_exact_scaling_degeneracy``, equal to 1e-12). Power data therefore determines only
Cd*A/eta, Crr, m/eta, mu*m and P_aux. Without further information m, eta, mu and Cd individually come from the
operator's learned prior (the training distribution), not from the log. The issue's tolerances on m (5 %) and
eta (3 %) are thus unreachable *in principle* from power data alone; they are met when one of the four is
known: ``--mass-kg`` (curb mass + occupants, e.g. from the spec sheet) fixes m and makes the other five fully
identifiable. Tests check (a) the identifiable combinations without an anchor and (b) all six with a mass
anchor, on held-out synthetic 15-min drives of three cars.

Protocols
---------
* Training (``train.py``): 1,500 synthetic 10-min windows (random cars in ``synthetic.TRAIN_BOX``, urban /
  suburban / highway profiles, 0.03 m/s speed noise, 150 W + 2 % power noise) + real windows: Tesla first
  757 s only (authors' time split) and the BMW training trips (by trip: every 4th trip in name order is a test
  trip, never seen in training). 2,500 Adam steps, batch 32 (25 % real), 1 thread.
* Tesla: estimate on the first 757 s, report the battery-power fit on the last 200 s.
* BMW i3: estimate on the concatenated training trips, report the fit on the test trips.
* Acceleration: derived from speed (Savitzky-Golay, 1.1 s) by default; the logged Tesla acceleration column
  fits clearly worse (see ``logs.py``).
* Road grade: a log with elevation (BMW i3) gets sin(alpha) = dz/ds over the distance driven (elevation
  sensor jumps taken out, smoothed over 200 m; ``logs.py``, "Road grade"), and the loss, the refinement, the
  least-squares baseline and the fit metrics use the grade term ``m g v sin(alpha)`` of
  :func:`~vega_core.energy.physics.battery_power_w`; the operator sees ``a + g sin(alpha)``
  (:func:`~vega_core.pino.operator.operator_accel`). ``vega pino estimate --json`` says so in ``fit.grade``;
  ``--flat`` ignores the elevation. Logs without elevation (Tesla, synthetic) are the paper's flat road,
  bit for bit as before.

Measured (``benchmarks/bench_pino.py``, shipped checkpoint, 2-core shared CPU)
-------------------------------------------------------------------------------
* Training (default config): 159-307 s (depending on machine load), 88k operator weights, 360 kB checkpoint.
  Held-out synthetic validation, raw operator: median |rel. error| m/eta 2.9 %, eta 6.5 %, m 6.6 %, Cd 11 %.
* Synthetic recovery, 15-min held-out drives (5 seeds x 3 cars), worst |error| after refinement:
  with mass anchor: Cd*A 1.8 %, Crr 6.0 %, eta 0.9 %, mu 1.2 %, P_aux 50 W;
  without anchor, identifiable combinations: Cd*A/eta 1.6 %, m/eta 0.9 %, mu*m 1.2 %, Crr 6.0 %, P_aux 52 W
  (m and eta individually: <= 3.4 %, but only because these cars lie near the centre of the training prior).
  Raw operator alone: Cd up to 26 %, P_aux up to 840 W off -- the refinement does the precise work.
  Least squares reaches the same identifiable combinations but wanders along the degeneracy
  (SUV: m -8.5 %, eta -7.9 %).
* Tesla Model 3, train first 757 s / test last 200 s (derived acceleration):
  PINO (refined) Cd 0.264, Crr 0.0078, m 2,040 kg, P_aux 1,393 W, eta 0.892, mu 0.935:
  test MAE 0.973 kW, RMSE 1.449 kW, R^2 0.9867 (raw operator: MAE 1.098 kW, R^2 0.9816);
  least squares: test MAE 0.959 kW, R^2 0.9870 but Cd 0.150 and eta 0.980 on their bounds (implausible).
  So the operator is 1.5 % worse in MAE than unconstrained least squares on this 200-s test, the price of
  keeping the poorly identified Cd (slow urban drive: drag is collinear with rolling resistance) plausible.
  With the logged acceleration column instead: MAE 1.90 kW, R^2 0.949 for both methods.
* BMW i3, by trip (35 training trips, 12 test trips, grade from elevation): PINO Cd 0.258, Crr 0.0094,
  m 1,591 kg, P_aux 2,134 W, eta 0.915, mu 0.844; test MAE 2.54 kW, RMSE 3.84 kW, R^2 0.9336 (least squares:
  MAE 2.54 kW, R^2 0.9336 -- equal). Per test trip R^2 0.84-0.98. Without the grade (``--flat``): MAE 2.58 kW,
  R^2 0.9309; on the hilly test samples (|sin alpha| >= 2 %) R^2 0.734 flat vs 0.768 with grade; with
  ``--hvac subtract`` MAE 2.25 -> 2.18 kW, R^2 0.9363 -> 0.9396, hilly R^2 0.832 -> 0.880, trip-energy error
  12.8 -> 10.5 % (``benchmarks/bench_pino_grade.py``, ``benchmarks/results/pino_grade.md``; Munich is flat:
  the median trip climbs 14 m). Much of the residual is cabin heating
  (winter trips draw up to ~30 kW transiently at start-up, which a constant P_aux cannot follow): with
  ``hvac="subtract"`` (``--hvac subtract``) test MAE 2.18 kW, R^2 0.9396 (least squares identical), base
  P_aux 522 W. The data fix m/eta ~ 1,730 kg and mu*m ~ 1,340 kg; m itself is the operator's prior. Range
  limits bound it: mu <= 0.95 needs m >= ~1.41 t, eta <= 0.92 needs m <= ~1.6 t, so 1.59 t sits a little above
  the ~1.3-1.5 t expected for an i3 with occupants (pass ``--mass-kg`` when the mass is known).
* Convergence, Tesla full log, every 30 s from 2 to 16 min: m, eta, mu within 5 % of their final values from
  the first window (2 min), P_aux after 10 min, Crr after 11 min, Cd after 14.5 min (it wanders 0.25-0.30).
* Estimation time: ~0.2-3 s per 15-min window; convergence of the Tesla log (28 windows): ~21 s.
  Estimation runs torch on one thread (``estimate.ESTIMATE_THREADS``): on the shared 2-core CPU a second thread
  made refinement of 99k samples 20x slower (54 s vs 2.5 s).
* Big logs (``benchmarks/bench_pino_logs.py``; was 5.1 GB and 3.5 min for 200 MB): a 200 MB Tesla-format CSV
  (6.0 M rows, 168 h: the real log repeated 630 times) takes 19.8 s and 900 MB peak RSS for the whole
  ``vega pino estimate`` (load + resample 4.5 s; load average ~2 on 2 cores). The log is streamed, the grid
  follows the samples (stray time stamps and long gaps cost nothing), logs over 600k samples are refined on an
  evenly strided subset of 600k (``estimate.MAX_REFINE_SAMPLES``), the operator sees pieces of <= 100k 1-Hz
  samples and the fit is computed in chunks. Logs up to 600k samples (all in the mirror) are unaffected.
"""
