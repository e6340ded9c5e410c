"""The VEGA agent: charge-aware routing MDP (:mod:`.env`), behaviour cloning (:mod:`.bc`), PPO (:mod:`.ppo`)
and the ``vega`` planners (:mod:`.policy_planner`)."""

from vega_core.paths import asset

#: the shipped policy (issue 15): ``vega train --config realistic``, one policy for every car ("vehicle" observation,
#: 24 library cars, terrain and site power, drawn reserves), warm-started from :data:`TABLE2_POLICY`
DEFAULT_POLICY = asset("policy/vega_policy.pt")
#: the policy shipped before issue 15: the full ``vega train --config default`` run (Table II observation,
#: "extended-need" action set, 8 M PPO steps, the paper's setting, one car); VEGA_POLICY=<this path>
TABLE2_POLICY = asset("policy/vega_policy_table2.pt")
#: the previous shipped policy ("extended" action set, 26-min quick run); select it with VEGA_POLICY=<this path>
EXTENDED_POLICY = asset("policy/vega_policy_extended.pt")
#: the previous shipped policy (``vega train --config quick``, 13-min PPO); VEGA_POLICY=<this path>
QUICK_POLICY = asset("policy/vega_policy_quick.pt")
PAPER_POLICY = asset("policy/vega_policy_paper.pt")  #: optional policy trained on the paper's action set
