"""Real drives: the energy of a logged drive as the trace, as the planner prices it and as measured
(:mod:`vega_core.drives.energy`, ``vega energy``). Above the planners: it uses the drive-log readers of
:mod:`vega_core.pino.logs`, the vehicle library and the trip conditions of :mod:`vega_core.planners.simulate`."""
