"""The shipped VEGA policy (assets/policy/vega_policy.pt): SF->NY on the real US graph, zero-shot fr / jp."""

from __future__ import annotations

import pytest

from vega_core.planners.trip import PlanOptions
from vega_core.rl import DEFAULT_POLICY
from vega_core.vehicles.load import load_vehicle

VP = load_vehicle("model3-pino")
pytestmark = pytest.mark.skipif(not DEFAULT_POLICY.is_file(), reason="no shipped policy in assets/policy")


def _resimulated_min_soc(trip) -> float:
    soc, low = trip.initial_soc_pct, trip.initial_soc_pct
    for st in trip.steps:
        soc = st.soc_pct if st.action == "charge" else soc - 100.0 * st.energy_kwh / VP.battery_kwh
        assert st.soc_pct == pytest.approx(soc, abs=1e-6)
        low = min(low, soc)
    return low


def test_shipped_policy_is_small_and_loads():
    from vega_core.rl.policy import MaskedPolicy

    assert DEFAULT_POLICY.stat().st_size < 2_000_000
    pol, meta = MaskedPolicy.load(DEFAULT_POLICY)
    assert meta["args"]["action_set"] == "extended-need" and meta["args"]["observation"] == "vehicle"
    assert pol.obs_dim == 32 and len(meta["vehicles"]) == 24  # issue 15: one policy for 24 library cars
    from vega_core.rl.conditions import HELD_OUT

    assert not any(h in v.lower() for v in meta["vehicles"] for h in HELD_OUT)  # the benchmark's cars are unseen


@pytest.mark.slow
def test_sf_to_ny_with_shipped_policy():
    """Greedy roll-outs are deterministic: the shipped policy reaches New York without depleting."""
    from vega_core.graph import load_region
    from vega_core.planners.registry import get_planner

    g = load_region("us")
    s, _ = g.nearest_node(37.7749, -122.4194)
    t, _ = g.nearest_node(40.7128, -74.0060)
    trip = get_planner("vega").fn(g, s, t, VP, PlanOptions.paper())
    assert trip.feasible, trip.reason
    assert trip.nodes[-1] == t
    assert _resimulated_min_soc(trip) > 0.0
    m = trip.metrics()
    assert 4000 < m["distance_km"] < 6000 and m["charging_stops"] >= 10


@pytest.mark.parametrize("region, a, b", [("fr", (48.8566, 2.3522), (43.6047, 1.4442)),
                                          ("jp", (35.6812, 139.7671), (33.5902, 130.4017))])
def test_zero_shot_regions_return_a_consistent_trip(region, a, b):
    from vega_core.graph import load_region
    from vega_core.planners.registry import get_planner

    g = load_region(region)
    s, _ = g.nearest_node(*a)
    t, _ = g.nearest_node(*b)
    trip = get_planner("vega").fn(g, s, t, VP, PlanOptions.paper())
    assert trip.planner == "vega" and trip.steps
    low = _resimulated_min_soc(trip)
    if trip.feasible:
        assert trip.nodes[-1] == t and low > 0.0
    else:
        assert trip.reason


def test_shipped_policies_default_run_and_quick():
    """The shipped policy is the realistic-config run warm-started from the Table II policy of the full default-config
    run (shipped beside it, with the quick-config one); both earlier policies still plan."""
    from vega_core.graph import load_region
    from vega_core.rl import DEFAULT_POLICY, QUICK_POLICY, TABLE2_POLICY
    from vega_core.rl.policy import MaskedPolicy
    from vega_core.rl.policy_planner import rollout

    _, meta = MaskedPolicy.load(DEFAULT_POLICY)
    assert meta["args"]["config"] == "realistic" and meta["args"]["init_policy"] == "table2"
    t2, meta = MaskedPolicy.load(TABLE2_POLICY)
    assert t2.obs_dim == 26 and meta["args"]["config"] == "default" and meta["global_step"] >= 8_000_000
    assert meta["teacher"]["coverage"] > 0.99
    _, meta = MaskedPolicy.load(QUICK_POLICY)
    assert meta["args"]["config"] == "quick"
    g = load_region("fr")
    s, _ = g.nearest_node(48.8566, 2.3522)
    t, _ = g.nearest_node(43.6047, 1.4442)
    trip = rollout(g, s, t, VP, PlanOptions.paper(), policy=QUICK_POLICY, name="vega")
    assert trip.feasible and trip.nodes[-1] == t and _resimulated_min_soc(trip) > 0.0
