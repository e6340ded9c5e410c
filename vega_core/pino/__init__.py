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
    vega pino estimate --csv FILE [--json] [--save-vehicle OUT.json] [--mass-kg M] [--t0 S --t1 S]
    vega pino convergence --csv FILE --rrd OUT.rrd [--svg OUT.svg] [--step-s 30] [--max-s 900]
    vega pino baseline --csv TRAIN [--test-csv TEST] [--json]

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
* smoothness/anchor prior: ``w_prior = 1e-5`` in refinement (towards the operator's estimate, or the previous
  window's estimate in a convergence run), 0 in training. It only decides directions the data cannot see;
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
  fits clearly worse (see ``logs.py``). BMW logs add g * road grade (elevation smoothed over 200 m).
"""
