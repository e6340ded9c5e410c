"""The vehicle library: EV presets built from public road-load, battery and charging data.

``vega vehicles build`` joins the EPA Test Car List (coast-down A, B, C and the equivalent test weight),
open-ev-data (battery, DC maximum, dimensions) and chargeprice (DC charging curves) into presets
(:mod:`vega_core.vehicles.build`), shipped as ``assets/vehicles/library.json``; :mod:`vega_core.vehicles.library`
reads that file and resolves names; ``vega vehicles
validate`` runs the EPA cycles (:mod:`vega_core.vehicles.cycles`). The joins are reviewed decisions
(:mod:`vega_core.vehicles.join`), the mapping of the coast-down curve is :mod:`vega_core.vehicles.roadload` and
what the data do not give comes from :mod:`vega_core.vehicles.rules`. The plugs a car accepts, per market and with
the North American NACS adapter rule, and the ``--connectors`` parser: :mod:`vega_core.vehicles.connectors`
(``accepted_connectors``, ``parse_connectors``). European presets without an EPA curve (road load by one rule) and
the WLTC cycle: :mod:`vega_core.vehicles.eu`, :func:`vega_core.vehicles.cycles.load_wltc`. See ``docs/vehicles.md``.
"""
